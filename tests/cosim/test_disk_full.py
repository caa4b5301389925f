"""A full disk while a command writes: a clear message naming the directory and what is kept,
exit status 1, no traceback, no temporary file left behind. The disk is really full: the
files are redirected to /dev/full, whose writes the kernel fails with ENOSPC."""
from __future__ import annotations

import builtins
import functools
from pathlib import Path

import pytest

import cosim.csv_log
import tests.batch_helpers as H
import tests.search_helpers as S
from cosim.batch.runner import run_batch
from cosim.cli import main
from cosim.search.estimate import run_estimate
from cosim.search.runner import run_search
from tests.conftest import ROOT

SEED = str(ROOT / "scenarios" / "seed_infinite_time.yaml")
DEV_FULL = Path("/dev/full")

pytestmark = pytest.mark.skipif(not DEV_FULL.exists(), reason="needs /dev/full (Linux)")


@pytest.fixture(autouse=True)
def full(tmp_path):
    """A link to /dev/full, the path the writers get: a writer that removes its half-written
    file on failure (pyarrow's write_table does) removes the link. Given /dev/full itself, it
    would remove the device when the tests run as root. Checked after each test."""
    link = tmp_path / "full"
    link.symlink_to(DEV_FULL)
    yield link
    assert DEV_FULL.is_char_device(), "a test removed /dev/full"


def leftovers(d: Path) -> list[str]:
    return sorted(p.name for p in d.iterdir() if p.name.endswith(".tmp"))


@pytest.mark.parametrize("name", ["trace.csv", "plans.csv"])
def test_run_on_a_full_disk_says_so_and_keeps_no_half_file(tmp_path, monkeypatch, capsys, name, full):
    # trace.csv fills its 1 MB buffer during the run (the failure comes out of the loop);
    # plans.csv is flushed only at the end (the failure comes out of the commit)
    real_open = builtins.open

    def open_full(path, *args, **kw):
        if Path(path).name.startswith(f".{name}."):
            return real_open(full, *args, **kw)
        return real_open(path, *args, **kw)

    monkeypatch.setattr(cosim.csv_log, "open", open_full, raising=False)
    out = tmp_path / "run"
    code = main(["run", SEED, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 1, err
    assert f"{out}: cannot write the run's files: No space left on device" in err
    assert "the run is incomplete (no summary.json)" in err and "Traceback" not in err
    assert not (out / "summary.json").exists() and not (out / name).exists()
    assert leftovers(out) == []
    # not a failure of the run: nothing reports it as an outcome
    assert "outcome" not in capsys.readouterr().out


def writes_to(full):
    """An atomic_write(path, write) that writes to `full` instead."""
    return lambda path, write: write(full)


def test_plot_on_a_full_disk_names_the_directory(tmp_path, monkeypatch, capsys, full):
    out = tmp_path / "run"
    assert main(["run", SEED, "--out", str(out), "--set", "simulation.duration=6"]) == 0
    import cosim.outputs
    real = cosim.outputs.atomic_write
    monkeypatch.setattr(cosim.outputs, "atomic_write", lambda path, write: (
        writes_to(full)(path, write) if Path(path).suffix == ".png" else real(path, write)))
    capsys.readouterr()
    assert main(["plot", str(out)]) == 1
    err = capsys.readouterr().err
    assert f"{out}: cannot write the figures: No space left on device; the run's files are untouched" in err
    assert "Traceback" not in err and (out / "summary.json").is_file()


@pytest.fixture(scope="module")
def searched(tmp_path_factory):
    d = tmp_path_factory.mktemp("search")
    f = S.write_search(d, runs=20)
    run_search(f, d / "o", workers=1, run_fn=S.synthetic_run, progress=False, plots=False)
    return d / "o"


@pytest.fixture(scope="module")
def batched(tmp_path_factory):
    d = tmp_path_factory.mktemp("batch")
    H.write_base(d)
    f = H.write_batch(d, {"scenario": "base.yaml", "runs": 6, "seed": 3,
                          "vary": {"traffic.lead.speed": {"uniform": [12, 18]}}})
    return run_batch(f, d / "o", workers=1, run_fn=H.fake_run, progress=False).out_dir


@pytest.mark.parametrize("fmt", ["markdown", "parquet"])
def test_report_output_on_a_full_disk_and_bad_output_paths(batched, tmp_path, monkeypatch, capsys, fmt,
                                                            full):
    import cosim.batch.report
    args = ["report", str(batched), "--format", fmt]
    assert main([*args, "--output", str(tmp_path / "no" / "t.md")]) == 2
    assert f"--output {tmp_path / 'no' / 't.md'}: the directory {tmp_path / 'no'} does not exist" \
        in capsys.readouterr().err
    assert main([*args, "--output", str(tmp_path)]) == 2
    assert "is a directory (give the name of a file)" in capsys.readouterr().err
    monkeypatch.setattr(cosim.batch.report, "atomic_write", writes_to(full))
    assert main([*args, "--output", str(tmp_path / "t.out")]) == 1
    err = capsys.readouterr().err
    assert f"{tmp_path / 't.out'}: cannot write the table:" in err and "No space left on device" in err
    assert "Traceback" not in err


def test_estimate_on_a_full_disk_keeps_its_runs_and_resumes(searched, tmp_path, monkeypatch, capsys):
    import cosim.search.estimate as E

    monkeypatch.setattr(E, "run_estimate", functools.partial(run_estimate, run_fn=S.synthetic_run,
                                                             progress=False))
    H.fill_disk_after(monkeypatch, 3)
    out = tmp_path / "e"
    assert main(["estimate", str(searched), "--runs", "12", "--out", str(out), "--workers", "1"]) == 1
    err = capsys.readouterr().err
    assert f"{out}: cannot write the estimate's files (No space left on device)" in err
    assert f"--out {out} --resume" in err and "Traceback" not in err
    monkeypatch.undo()                              # room on the disk again
    meta = run_estimate(searched, 12, out, resume=True, workers=1, run_fn=S.synthetic_run, progress=False)
    ref = run_estimate(searched, 12, tmp_path / "ref", workers=1, run_fn=S.synthetic_run, progress=False)
    assert meta["runs_done"] == 12 and meta["estimate"] == ref["estimate"]
