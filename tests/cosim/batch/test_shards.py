"""A batch in shards (`cosim batch --shard K/N`, one per job of a job array) and `cosim merge`:
the merged directory is the batch run in one piece (runs table, summary, paired table, scenario
files), a partial merge resumes to it, and mixing batches or shards is refused with the reason.
Fake run functions here; tests/cosim/batch/test_batch_real.py shards real runs."""
import argparse
import json

import pandas as pd
import pytest

import tests.batch_helpers as H
from cosim.batch.batch_file import load_batch
from cosim.batch.command import batch_command
from cosim.batch.journal import read_journal
from cosim.batch.plan import plan_runs
from cosim.batch.runner import run_batch
from cosim.batch.shards import Shard, merge_shards, parse_shard
from cosim.batch.tables import read_runs
from cosim.cli import main
from cosim.errors import InputError

FAMILY = {"scenario": "base.yaml", "runs": 11, "seed": 7, "sampling": "lhs",
          "vary": {"traffic.lead.speed": {"uniform": [12, 18]},
                   "traffic.oncoming_car.x": {"uniform": [800, 2500]},
                   "ego.set_speed": {"choice": [20, 22, 25]}},
          "group_by": ["ego.set_speed"]}
PAIRED = {"scenario": "base.yaml", "runs": 10, "seed": 3, "pair_by": ["ego.driver"],
          "vary": {"ego.driver": {"choice": ["planner", "sumo"]},
                   "traffic.lead.speed": {"uniform": [12, 17]}}}


def family(tmp_path, spec=FAMILY, name="batch.yaml"):
    H.write_base(tmp_path)
    return H.write_batch(tmp_path, spec, name=name)


def shards(bf, tmp_path, n, which=None):
    dirs = []
    for k in which or range(1, n + 1):
        res = run_batch(bf, tmp_path / f"shard{k}", workers=1, run_fn=H.fake_run, progress=False,
                        shard=Shard(k, n))
        assert not res.interrupted
        dirs.append(res.out_dir)
    return dirs


def same_dir(a, b):
    pd.testing.assert_frame_equal(read_runs(a), read_runs(b))
    assert read_journal(a) == read_journal(b)           # the whole batch's in finishing order
    for name in ("summary.csv", "summary.md", "paired.csv", "paired.md"):
        assert (a / name).is_file() == (b / name).is_file(), name
        if (a / name).is_file():
            assert (a / name).read_text() == (b / name).read_text(), name
    scen = sorted(p.name for p in (b / "scenarios").iterdir())
    assert sorted(p.name for p in (a / "scenarios").iterdir()) == scen
    for name in scen:
        assert (a / "scenarios" / name).read_text() == (b / "scenarios" / name).read_text()


@pytest.mark.parametrize("spec, n", [(FAMILY, 3), (FAMILY, 4), (PAIRED, 3)])
def test_merged_shards_are_the_batch_run_in_one_piece(tmp_path, spec, n):
    bf = family(tmp_path, spec)
    dirs = shards(bf, tmp_path, n)
    whole = run_batch(bf, tmp_path / "whole", workers=2, run_fn=H.fake_run, progress=False)
    # every run in exactly one shard; a paired point's runs in the same shard
    owned = [set(read_journal(d)) for d in dirs]
    assert sorted(i for s in owned for i in s) == list(range(whole.total))
    size = load_batch(bf).pair_size
    for s in owned:
        assert all({p * size + j for j in range(size)} <= s for p in {i // size for i in s})
    meta, _ = merge_shards(tmp_path / "merged", dirs)
    same_dir(tmp_path / "merged", tmp_path / "whole")
    assert meta["status"] == "complete" and meta["runs_done"] == whole.total and meta["shard"] is None
    assert [m["shard"] for m in meta["merged_from"]] == [f"{k}/{n}" for k in range(1, n + 1)]
    assert len(meta["sessions"]) == n
    shard_meta = json.loads((dirs[0] / "batch.json").read_text())
    assert shard_meta["shard"] == f"1/{n}" and shard_meta["shard_runs"] == len(owned[0])
    assert shard_meta["status"] == "complete"


def test_a_partial_merge_resumes_to_the_whole_batch(tmp_path):
    bf = family(tmp_path)
    dirs = shards(bf, tmp_path, 3, which=[1, 3])
    meta, _ = merge_shards(tmp_path / "merged", dirs)
    assert meta["status"] == "interrupted" and meta["runs_done"] == 4 + 3
    res = run_batch(bf, tmp_path / "merged", workers=1, run_fn=H.fake_run, progress=False, resume=True)
    assert res.ran == 4 and res.done == 11 and not res.interrupted
    run_batch(bf, tmp_path / "whole", workers=1, run_fn=H.fake_run, progress=False)
    same_dir(tmp_path / "merged", tmp_path / "whole")


def test_a_shard_resumes_only_as_itself(tmp_path):
    bf = family(tmp_path)
    part = run_batch(bf, tmp_path / "s2", workers=1, run_fn=H.fake_run, progress=False,
                     shard=Shard(2, 3), stop_after=2)
    assert part.interrupted and part.total == 4 and part.done == 2
    with pytest.raises(InputError, match=r"holds shard 2/3 of this batch; resume it with --shard 2/3"):
        run_batch(bf, tmp_path / "s2", workers=1, run_fn=H.fake_run, resume=True)
    with pytest.raises(InputError, match=r"holds shard 2/3 of this batch"):
        run_batch(bf, tmp_path / "s2", workers=1, run_fn=H.fake_run, resume=True, shard=Shard(1, 3))
    res = run_batch(bf, tmp_path / "s2", workers=1, run_fn=H.fake_run, progress=False, resume=True,
                    shard=Shard(2, 3))
    assert res.done == 4 and res.ran == 2 and sorted(read_journal(tmp_path / "s2")) == [1, 4, 7, 10]
    whole = run_batch(bf, tmp_path / "whole", workers=1, run_fn=H.fake_run, progress=False)
    with pytest.raises(InputError, match=r"holds the whole batch; resume it with no --shard"):
        run_batch(bf, whole.out_dir, workers=1, run_fn=H.fake_run, resume=True, shard=Shard(1, 2))


@pytest.mark.parametrize("text", ["0/3", "4/3", "3", "a/b", "1/0", "-1/2", "1/2/3"])
def test_bad_shard_is_refused_with_the_rule(text):
    with pytest.raises(InputError, match=r"--shard: must be K/N with 1 <= K <= N"):
        parse_shard(text)


def test_batch_command_with_a_bad_shard_exits_2_before_running(tmp_path, capsys):
    bf = family(tmp_path)
    assert main(["batch", str(bf), "--out", str(tmp_path / "o"), "--shard", "5/4"]) == 2
    assert "--shard: must be K/N with 1 <= K <= N" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_merge_refuses_mixed_batches_changed_runs_and_its_own_inputs(tmp_path, capsys):
    bf = family(tmp_path)
    dirs = shards(bf, tmp_path, 2)
    other = run_batch(family(tmp_path, {**FAMILY, "seed": 8}, name="other.yaml"), tmp_path / "other",
                      workers=1, run_fn=H.fake_run, progress=False).out_dir
    assert main(["merge", str(tmp_path / "m"), str(dirs[0]), str(other)]) == 2
    assert f"{other}: holds a different batch from {dirs[0]}" in capsys.readouterr().err
    assert not (tmp_path / "m").exists()
    # the same run in two directories with other results
    copy = tmp_path / "copy"
    copy.mkdir()
    (copy / "batch.json").write_text((dirs[0] / "batch.json").read_text())
    line = json.loads((dirs[0] / "runs.jsonl").read_text().splitlines()[0])
    (copy / "runs.jsonl").write_text(json.dumps({**line, "min_gap_m": -1.0}) + "\n")
    assert main(["merge", str(tmp_path / "m"), *map(str, dirs), str(copy)]) == 2
    assert f"{copy}: run {line['run']} differs from the same run in {dirs[0]}" in capsys.readouterr().err
    assert main(["merge", str(dirs[0]), str(dirs[0]), str(dirs[1])]) == 2
    assert "is one of the directories to merge" in capsys.readouterr().err
    assert main(["merge", str(tmp_path / "m"), str(tmp_path / "nope")]) == 2
    assert f"{tmp_path / 'nope'}: not a directory" in capsys.readouterr().err
    # the same shard twice is read once
    assert main(["merge", str(tmp_path / "m"), str(dirs[0]), str(dirs[0]), str(dirs[1])]) == 0
    out = capsys.readouterr().out
    assert out.startswith("11 of 11 runs (0 errors) from 2 directories")


def test_merge_notes_shards_made_by_other_code(tmp_path, capsys):
    bf = family(tmp_path)
    dirs = shards(bf, tmp_path, 2)
    for d, commit in zip(dirs, ("a" * 40, "b" * 40), strict=True):
        meta = json.loads((d / "batch.json").read_text())
        meta["sessions"][0]["git_commit"] = commit
        (d / "batch.json").write_text(json.dumps(meta))
    assert main(["merge", str(tmp_path / "m"), *map(str, dirs)]) == 0
    err = capsys.readouterr().err
    assert "note: the merged runs were made by 2 git commits (aaaaaaaaaaaa, bbbbbbbbbbbb)" in err


def test_merge_refuses_a_shard_that_is_still_running(tmp_path, capsys):
    from cosim import outdir
    bf = family(tmp_path)
    dirs = shards(bf, tmp_path, 2)
    with outdir.locked(dirs[1]):         # as a batch writing there holds it
        assert main(["merge", str(tmp_path / "m"), *map(str, dirs)]) == 2
    err = capsys.readouterr().err
    assert f"{dirs[1]} is in use by process" in err and "another cosim command is writing there" in err
    assert not (tmp_path / "m").exists()


def test_batch_command_names_the_shard_and_its_resume(tmp_path, capsys, monkeypatch):
    import cosim.batch.command as C
    bf = family(tmp_path)
    real = C.run_batch
    monkeypatch.setattr(C, "run_batch", lambda *a, **kw: real(*a, **kw, run_fn=H.fake_run, stop_after=1))
    args = argparse.Namespace(batch=str(bf), out=str(tmp_path / "o"), workers=1, scheduler=None,
                              resume=False, force=False, run_timeout=60.0, shard="2/3")
    assert batch_command(args) == 130
    captured = capsys.readouterr()
    assert captured.out.startswith("shard 2/3 of 11 runs: 1 of 4 runs")
    assert f"`cosim batch {bf} --out {tmp_path / 'o'} --shard 2/3 --resume`" in captured.err


@pytest.fixture
def read_only(tmp_path):
    """Make a directory read-only for this process: chmod for a user, a read-only bind mount
    for root (whom permissions do not stop); skipped where neither can be done."""
    import os
    import subprocess
    mounted = []

    def make(d):
        if os.geteuid() != 0:
            for p in [d, *d.rglob("*")]:
                p.chmod(0o555 if p.is_dir() else 0o444)
            return d
        ro = d.with_name(d.name + "-ro")
        ro.mkdir()
        if subprocess.run(["mount", "--bind", str(d), str(ro)], capture_output=True).returncode != 0:
            pytest.skip("cannot make a bind mount here")
        mounted.append(ro)
        if subprocess.run(["mount", "-o", "remount,ro,bind", str(ro)], capture_output=True).returncode != 0:
            pytest.skip("cannot make a read-only mount here")
        return ro

    yield make
    for ro in mounted:
        subprocess.run(["umount", str(ro)], capture_output=True)


def test_merge_reads_an_archived_read_only_shard(tmp_path, read_only):
    bf = family(tmp_path)
    dirs = shards(bf, tmp_path, 2)
    archived = read_only(dirs[0])
    meta, _ = merge_shards(tmp_path / "m", [archived, dirs[1]])
    assert meta["status"] == "complete" and meta["runs_done"] == 11
    assert [m["runs_done"] for m in meta["merged_from"]] == [6, 5]


def test_dry_run_lists_the_runs_checks_them_and_writes_nothing(tmp_path, capsys):
    bf = family(tmp_path)
    out = tmp_path / "o"
    assert main(["batch", str(bf), "--out", str(out), "--dry-run", "--shard", "2/3"]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith(f"{bf}: shard 2/3: 4 of 11 runs (lhs, seed 7), into {out}; nothing run")
    plans = {p.run: p for p in plan_runs(load_batch(bf), None, write=False)}
    listed = [int(line.split("|")[1]) for line in printed.splitlines()[3:] if line.startswith("|")]
    assert listed == [1, 4, 7, 10] and all(str(plans[i].seed) in printed for i in listed)
    assert not out.exists()
    # runs whose drawn values make an invalid scenario: named, counted, exit status 2
    bad = family(tmp_path, {**FAMILY, "group_by": [], "vary": {"traffic.lead.speed": {"uniform": [-6, 14]}}},
                 name="bad.yaml")
    assert main(["batch", str(bad), "--out", str(out), "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert "traffic[0].speed: must be >= 0" in err
    n_bad = sum(1 for p in plan_runs(load_batch(bad), None, write=False) if p.error)
    assert n_bad > 0 and f"{bad}: {n_bad} of 11 runs have an invalid scenario" in err
    assert not out.exists()
