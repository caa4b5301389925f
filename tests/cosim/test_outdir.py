"""Output directories: --force removes only what cosim wrote, one command at a time per
directory (a real lock held by a real process), scenario names that cannot escape runs/.
Everything through the real `cosim` command."""
import json
import os
import signal
import subprocess
import sys
import time

import pandas as pd
import yaml

from tests.conftest import SCENARIOS, make_scenario
from tests.proc_helpers import ROOT, run_cosim

SHORT = make_scenario(simulation={"duration": 2, "step": 0.05, "seed": 1},
                      traffic=[{"id": "lead", "lane": "ego", "x": 300, "speed": 15.0}])


def write(path, data):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def ok(d):
    assert d.returncode == 0 and not d.killed, d.stderr
    return d


def test_force_removes_what_cosim_wrote_and_nothing_of_the_users(tmp_path):
    out = tmp_path / "study"
    # the user keeps the batch files inside the output directory, as in the issue
    write(out / "scenarios" / "base.yaml", SHORT)
    compare = write(out / "scenarios" / "b.yaml", {
        "scenario": "base.yaml", "sampling": "grid", "seed": 1,
        "vary": {"ego.driver": {"choice": ["planner", "sumo"]}}, "group_by": ["ego.driver"]})
    ok(run_cosim(["batch", compare, "--out", out, "--force", "--workers", "1"]))
    ok(run_cosim(["report", out, "--plot"]))
    assert (out / "comparison.csv").is_file() and (out / "plots" / "distributions.png").is_file()
    (out / "notes.txt").write_text("mine")
    (out / "plots" / "my_figure.png").write_text("mine")
    (out / "scenarios" / "notes.txt").write_text("mine")

    single = write(out / "scenarios" / "b2.yaml", {"scenario": "base.yaml", "runs": 1, "seed": 2})
    ok(run_cosim(["batch", single, "--out", out, "--force", "--workers", "1"]))
    assert len(pd.read_csv(out / "runs.csv")) == 1
    # the earlier batch's files are gone: no stale comparison, plots or run files
    assert not (out / "comparison.csv").exists() and not (out / "comparison.md").exists()
    assert sorted(p.name for p in (out / "plots").iterdir()) == ["my_figure.png"]
    assert sorted(p.name for p in (out / "scenarios").iterdir()) == [
        "b.yaml", "b2.yaml", "base.yaml", "notes.txt", "run_00000.yaml"]
    assert (out / "notes.txt").read_text() == "mine"
    assert json.loads((out / "batch.json").read_text())["batch_file"] == str(single)


def test_force_refuses_where_a_file_of_the_users_would_be_overwritten(tmp_path):
    base = write(tmp_path / "base.yaml", SHORT)
    batch = write(tmp_path / "b.yaml", {"scenario": "base.yaml", "runs": 1, "seed": 2})
    out = tmp_path / "mine"
    out.mkdir()
    (out / "summary.md").write_text("my own summary")
    d = run_cosim(["batch", batch, "--out", out, "--force"], timeout=60)
    assert d.returncode == 2 and "Traceback" not in d.stderr
    assert f"{out}: --force would overwrite summary.md, which cosim did not write" in d.stderr
    assert sorted(p.name for p in out.iterdir()) == ["summary.md"]
    assert (out / "summary.md").read_text() == "my own summary"
    (out / "summary.md").unlink()
    (out / "trace.csv").write_text("my own trace")
    d = run_cosim(["run", base, "--out", out, "--force"], timeout=60)
    assert d.returncode == 2 and f"{out}: --force would overwrite trace.csv" in d.stderr
    assert (out / "trace.csv").read_text() == "my own trace"
    assert sorted(p.name for p in out.iterdir()) == ["trace.csv"]


def test_force_in_a_directory_written_before_manifests(tmp_path):
    # a batch directory of the previous version: no .cosim-files, its batch.json marks it
    write(tmp_path / "base.yaml", SHORT)
    batch = write(tmp_path / "b.yaml", {"scenario": "base.yaml", "runs": 2, "seed": 2})
    out = tmp_path / "old"
    ok(run_cosim(["batch", batch, "--out", out, "--workers", "1"]))
    (out / ".cosim-files").unlink()
    (out / "scenarios" / "mine.txt").write_text("mine")
    ok(run_cosim(["batch", batch, "--out", out, "--force", "--workers", "1"]))
    assert sorted(p.name for p in (out / "scenarios").iterdir()) == ["mine.txt", "run_00000.yaml", "run_00001.yaml"]
    assert len(pd.read_csv(out / "runs.csv")) == 2


def test_one_command_at_a_time_in_a_directory_and_a_dead_holders_lock_is_taken_over(tmp_path):
    RUNS = 300
    write(tmp_path / "base.yaml", yaml.safe_load((SCENARIOS / "seed_oncoming_car.yaml").read_text()))
    # enough runs (about 6 per second here) for the batch to hold the lock through the refusals
    batch = write(tmp_path / "b.yaml", {"scenario": "base.yaml", "runs": RUNS, "seed": 3, "sampling": "lhs",
                                        "vary": {"traffic.lead.speed": {"uniform": [12, 18]}}})
    other = write(tmp_path / "other.yaml", {"scenario": "base.yaml", "runs": 3, "seed": 4})
    out = tmp_path / "out"
    first = subprocess.Popen([sys.executable, "-m", "cosim", "batch", str(batch), "--out", str(out),
                              "--workers", "1"], cwd=ROOT, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while not (out / "runs.jsonl").is_file() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert first.poll() is None and (out / ".cosim.lock").read_text().strip() == str(first.pid)
        in_use = f"{out} is in use by process {first.pid}"
        for args in (["batch", other, "--out", out], ["batch", other, "--out", out, "--force"],
                     ["batch", batch, "--out", out, "--resume"],
                     ["run", tmp_path / "base.yaml", "--out", out, "--force"],
                     ["report", out, "--plot"]):
            d = run_cosim(args, timeout=60)
            assert d.returncode == 2 and in_use in d.stderr and "Traceback" not in d.stderr, (args, d.stderr)
            # at once: it does not wait for the batch holding the lock (which runs for minutes);
            # the bound leaves room for a loaded machine's start-up, not for waiting
            assert d.seconds < 15
        assert first.poll() is None          # still running: the refusals took nothing from it
    finally:
        os.killpg(first.pid, signal.SIGKILL)    # a hard kill: its lock file stays behind
        first.wait()
    assert (out / ".cosim.lock").read_text().strip() == str(first.pid)
    ok(run_cosim(["batch", batch, "--out", out, "--resume", "--workers", "1"], timeout=300))
    runs = pd.read_csv(out / "runs.csv")
    assert list(runs.run) == list(range(RUNS)) and (runs.error.isna() | (runs.error == "")).all()
    assert json.loads((out / "batch.json").read_text())["batch_file"] == str(batch)
    assert not (out / ".cosim.lock").exists()


def test_a_scenario_name_cannot_escape_runs(tmp_path):
    work = tmp_path / "work"
    work.mkdir()
    outside = tmp_path / "outside"
    for name in ("../../outside", str(outside), ".."):
        f = write(tmp_path / "s.yaml", {**SHORT, "name": name})
        ok(run_cosim(["run", f, "--force"], cwd=work))
    assert not outside.exists() and sorted(os.listdir(tmp_path)) == ["s.yaml", "work"]
    made = sorted(os.listdir(work / "runs"))
    assert made == sorted(["_.._outside", str(outside).replace("/", "_"), "run"])
    for d in made:
        assert (work / "runs" / d / "summary.json").is_file()


def test_result_files_respect_the_umask(tmp_path):
    # a shared server: umask 027 lets the group read every result, 077 nobody else
    write(tmp_path / "base.yaml", SHORT)
    batch = write(tmp_path / "b.yaml", {"scenario": "base.yaml", "sampling": "grid", "seed": 1,
                                        "vary": {"ego.driver": {"choice": ["planner", "sumo"]}}})
    for umask in (0o027, 0o077):
        run_dir, batch_dir = tmp_path / f"run{umask:o}", tmp_path / f"batch{umask:o}"
        keep = dict(preexec_fn=lambda umask=umask: os.umask(umask))
        ok(run_cosim(["run", tmp_path / "base.yaml", "--out", run_dir, "--plot"], **keep))
        ok(run_cosim(["batch", batch, "--out", batch_dir, "--workers", "1"], **keep))
        ok(run_cosim(["report", batch_dir, "--plot"], **keep))
        files = {p.relative_to(d).as_posix(): p for d in (run_dir, batch_dir) for p in d.rglob("*")}
        assert {"summary.json", "trace.csv", "traffic.csv", "inputs.png", "runs.jsonl", "runs.parquet",
                "runs.csv", "batch.json", "scenarios/run_00001.yaml", "plots/distributions.png"} <= set(files)
        for p in files.values():
            want = (0o777 if p.is_dir() else 0o666) & ~umask
            assert p.stat().st_mode & 0o777 == want, (p, oct(p.stat().st_mode))
