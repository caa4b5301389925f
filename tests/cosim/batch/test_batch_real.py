"""Batches of real closed-loop runs (libsumo + planner): small families of 10 s scenarios."""
import argparse
import json
import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

import tests.batch_helpers as H
from cosim.batch.journal import read_journal
from cosim.batch.report import report_command
from cosim.batch.runner import run_batch
from cosim.batch.tables import TIMING_COLUMNS, read_runs

FAMILY = {
    "scenario": "base.yaml",
    "runs": 5,
    "seed": 11,
    "sampling": "lhs",
    "vary": {
        "traffic.lead.speed": {"uniform": [12, 17]},
        "traffic.oncoming_car.x": {"uniform": [600, 2000]},
    },
}


def comparable(df: pd.DataFrame) -> pd.DataFrame:
    """The table without the columns that measure the machine (wall and planner times)."""
    return df.drop(columns=[c for c in TIMING_COLUMNS if c in df.columns])


@pytest.fixture(scope="module")
def family(tmp_path_factory):
    d = tmp_path_factory.mktemp("family")
    H.write_base(d)
    return H.write_batch(d, FAMILY)


@pytest.fixture(scope="module")
def sequential(family, tmp_path_factory):
    return run_batch(family, tmp_path_factory.mktemp("seq") / "out", workers=1)


def test_sequential_batch(sequential):
    t = sequential.table
    assert len(t) == 5 and not sequential.interrupted
    assert (t["error"] == "").all(), t["error"].tolist()
    assert set(t["outcome"]) <= {"overtake", "no_overtake", "aborted", "collision", "off_road"}
    assert (t["sim_time_s"] > 0).all() and (t["plans"] > 0).all()
    assert (t["seed"] == [r["seed"] for r in t.to_dict("records")]).all()
    assert sequential.summary.iloc[0]["runs"] == 5


def test_two_local_workers_same_table(family, sequential, tmp_path):
    res = run_batch(family, tmp_path / "out", workers=2)
    pd.testing.assert_frame_equal(comparable(res.table), comparable(sequential.table))


def test_dask_local_cluster_same_table(family, sequential, tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=":0") as cluster:
        res = run_batch(family, tmp_path / "out", scheduler=cluster.scheduler_address)
    pd.testing.assert_frame_equal(comparable(res.table), comparable(sequential.table))


def test_interrupted_then_resumed_same_table(family, sequential, tmp_path):
    out = tmp_path / "out"
    part = run_batch(family, out, workers=2, stop_after=2)
    assert part.interrupted and len(read_runs(out)) == 2
    # drop one more finished run from the journal, as if the batch died before writing it
    lines = (out / "runs.jsonl").read_text().splitlines(keepends=True)
    (out / "runs.jsonl").write_text("".join(lines[:1]))
    res = run_batch(family, out, workers=2, resume=True)
    assert res.ran == 4 and not res.interrupted
    pd.testing.assert_frame_equal(comparable(res.table), comparable(sequential.table))
    pd.testing.assert_frame_equal(comparable(read_runs(out)), comparable(read_runs(sequential.out_dir)))


def test_sigterm_to_the_job_keeps_runs_then_resume_gives_the_same_table(family, sequential, tmp_path):
    # a cluster's scheduler (or `timeout`, systemd) stops a job with SIGTERM to its processes:
    # the batch must stop as on Ctrl-C, its worker must not turn its run into an error row
    out = tmp_path / "out"
    p = subprocess.Popen([sys.executable, "-m", "cosim", "batch", str(family), "--out", str(out),
                          "--workers", "1"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, start_new_session=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not read_journal(out) and p.poll() is None:
        time.sleep(0.02)
    os.killpg(p.pid, signal.SIGTERM)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 143, err
    assert "Traceback" not in err
    kept = read_journal(out)
    assert 1 <= len(kept) < 5
    assert f"terminated (SIGTERM): {len(kept)} of 5 runs kept; continue with `cosim batch {family} " \
           f"--out {out} --resume`" in err
    assert all(r["outcome"] != "error" for r in kept.values())
    assert len(read_runs(out)) == len(kept)            # the tables were written
    assert json.loads((out / "batch.json").read_text())["status"] == "interrupted"
    res = run_batch(family, out, workers=2, resume=True)
    assert res.ran == 5 - len(kept) and not res.interrupted
    pd.testing.assert_frame_equal(comparable(res.table), comparable(sequential.table))


def test_failed_runs_are_rows_and_counted(tmp_path):
    H.write_base(tmp_path)
    bf = H.write_batch(tmp_path, {"scenario": "base.yaml", "seed": 2, "sampling": "grid",
                                  # 14.0 kills its worker, -2.0 is an invalid speed
                                  "vary": {"traffic.lead.speed": {"choice": [15.0, 14.0, -2.0, 12.0]}}})
    res = run_batch(bf, tmp_path / "out", workers=2, run_fn=H.real_or_kill)
    t = res.table
    assert len(t) == 4
    assert t.loc[1, "outcome"] == "error" and t.loc[1, "error"] == "the worker process exited with code 9"
    assert t.loc[2, "outcome"] == "error" and "traffic[0].speed: must be >= 0" in t.loc[2, "error"]
    assert (t.loc[[0, 3], "error"] == "").all() and (t.loc[[0, 3], "outcome"] != "error").all()
    s = res.summary.iloc[0]
    assert s["runs"] == 4 and s["errors"] == 2 and s["n_error"] == 2
    assert len(read_journal(tmp_path / "out")) == 4


def test_report_regroups_and_plots(sequential, capsys):
    d = sequential.out_dir
    args = argparse.Namespace(dir=str(d), by=None, format="markdown", plot=True)
    assert report_command(args) == 0
    out = capsys.readouterr().out
    assert out.split()[:2] == ["|", "runs"] and "success CI low" in out   # headers for people
    pngs = sorted(p.name for p in (d / "plots").glob("*.png"))
    assert pngs == ["distributions.png", "success_map_traffic.lead.speed__traffic.oncoming_car.x.png",
                    "success_vs_traffic.lead.speed.png", "success_vs_traffic.oncoming_car.x.png"]
    args = argparse.Namespace(dir=str(d), by=["outcome"], format="csv", plot=False)
    assert report_command(args) == 0
    csv = capsys.readouterr().out
    assert csv.splitlines()[0].startswith("outcome,runs,success_rate")
    args = argparse.Namespace(dir=str(d), by=["traffic.lead.speed"], format="latex", plot=False)
    assert report_command(args) == 0
    assert r"\begin{tabular}" in capsys.readouterr().out


def test_report_plots_in_pdf_for_papers(sequential, tmp_path):
    import shutil
    d = tmp_path / "copy"
    shutil.copytree(sequential.out_dir, d)
    args = argparse.Namespace(dir=str(d), by=None, format="markdown", plot=True, figure_format="pdf")
    assert report_command(args) == 0
    pdfs = sorted(p.name for p in (d / "plots").glob("*.pdf"))
    assert pdfs == ["distributions.pdf", "success_map_traffic.lead.speed__traffic.oncoming_car.x.pdf",
                    "success_vs_traffic.lead.speed.pdf", "success_vs_traffic.oncoming_car.x.pdf"]
    assert all((d / "plots" / p).read_bytes().startswith(b"%PDF-") for p in pdfs)
    assert {f"plots/{p}" for p in pdfs} <= set((d / ".cosim-files").read_text().splitlines())


def test_cli_batch_and_report(family, tmp_path):
    out = tmp_path / "cli"
    cmd = [sys.executable, "-m", "cosim", "batch", str(family), "--out", str(out), "--workers", "2"]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert "5 of 5 runs" in p.stdout
    meta = json.loads((out / "batch.json").read_text())
    assert meta["status"] == "complete" and meta["sumo_version"] == "1.28.0"
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert p.returncode == 2 and "not empty" in p.stderr and "Traceback" not in p.stderr
    p = subprocess.run([sys.executable, "-m", "cosim", "report", str(out), "--by", "nope"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 2 and "--by nope" in p.stderr and "Traceback" not in p.stderr


def test_shards_on_the_command_line_merge_into_the_sequential_table(family, sequential, tmp_path):
    # a job array of two: each job runs its shard, then `cosim merge` joins them
    dirs = []
    for k in (1, 2):
        d = tmp_path / f"shard_{k}"
        p = subprocess.run([sys.executable, "-m", "cosim", "batch", str(family), "--out", str(d),
                            "--shard", f"{k}/2", "--workers", "1"], capture_output=True, text=True,
                           timeout=300)
        assert p.returncode == 0, p.stderr
        assert p.stdout.startswith(f"shard {k}/2 of 5 runs: {3 if k == 1 else 2} of")
        dirs.append(d)
    p = subprocess.run([sys.executable, "-m", "cosim", "merge", str(tmp_path / "all"), *map(str, dirs)],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith("5 of 5 runs (0 errors) from 2 directories")
    pd.testing.assert_frame_equal(comparable(read_runs(tmp_path / "all")),
                                  comparable(read_runs(sequential.out_dir)))
    for i in range(5):      # each run's file reproduces it alone, as in the sequential batch
        name = f"scenarios/run_{i:05d}.yaml"
        assert (tmp_path / "all" / name).read_text() == (sequential.out_dir / name).read_text()


def test_run_file_reproduces_the_run_alone(sequential):
    from cosim.runner import run_scenario
    from cosim.scenario import load_scenario
    row = sequential.table.iloc[3]
    summary = run_scenario(load_scenario(sequential.out_dir / "scenarios" / "run_00003.yaml"))
    for k in ("outcome", "seed", "min_gap_m", "min_ttc_s", "time_in_left_lane_s", "plans", "max_abs_steer_rad"):
        assert summary[k] == row[k] or (summary[k] is None and pd.isna(row[k])), k


def test_disk_full_mid_batch_keeps_finished_rows_and_resume_completes(family, sequential, tmp_path,
                                                                      monkeypatch, capsys):
    import cosim.batch.command as B

    out = tmp_path / "out"
    H.fill_disk_after(monkeypatch, 3)
    args = argparse.Namespace(batch=str(family), out=str(out), workers=1, scheduler=None,
                              resume=False, force=False, run_timeout=120.0)
    assert B.batch_command(args) == 1
    err = capsys.readouterr().err
    assert "No space left on device" in err and "--resume" in err and "Traceback" not in err
    monkeypatch.undo()                              # room on the disk again
    assert len(read_journal(out)) >= 3              # the rows written before the disk filled
    res = run_batch(family, out, workers=1, resume=True)
    assert not res.interrupted
    pd.testing.assert_frame_equal(comparable(res.table), comparable(sequential.table))
