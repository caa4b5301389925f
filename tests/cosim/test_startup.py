"""Start-up: `cosim validate`, `cosim run` and a batch run import only what they use
(docs/cosim.md "Batch engine and start-up"). Behaviour, not timing: each command runs in a fresh interpreter
and reports the heavy packages left in sys.modules."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import yaml

from tests.conftest import ROOT

HEAVY = ("pandas", "matplotlib", "dask", "distributed", "pyarrow", "optuna")

_PROBE = """
import json, sys
from cosim.cli import main
code = main(sys.argv[2:])
print(json.dumps({"code": code, "loaded": sorted(m for m in sys.modules if m.split('.')[0] in
                  sys.argv[1].split(','))}))
"""


def _probe(args: list[str], watched: tuple[str, ...], cwd: Path) -> dict:
    done = subprocess.run([sys.executable, "-c", _PROBE, ",".join(watched), *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_validate_imports_no_arrays_tables_plots_cluster_or_solver(tmp_path):
    # numpy too: checking a file needs no array (the road lives in ego/road.py, a batch's
    # draws import numpy when they are drawn), and numpy is a third of validate's start-up
    watched = HEAVY + ("numpy", "scipy", "osqp", "libsumo")
    out = _probe(["validate", str(ROOT / "scenarios" / "seed_oncoming_car.yaml"),
                  str(ROOT / "scenarios" / "batch_seed_family.yaml"),
                  str(ROOT / "scenarios" / "search_braking_leader.yaml")], watched, tmp_path)
    assert out["code"] == 0
    assert out["loaded"] == []


def test_validate_of_a_bad_file_imports_nothing_heavy_either(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nroad: {length: -5}\n")
    done = subprocess.run([sys.executable, "-c", _PROBE, ",".join(HEAVY), "validate", str(bad)],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert json.loads(done.stdout.strip().splitlines()[-1]) == {"code": 2, "loaded": []}
    assert "bad.yaml" in done.stderr and "Traceback" not in done.stderr


def test_search_reports_a_bad_file_before_loading_runs_or_tables(tmp_path):
    # `cosim search` with a broken file says so at once (it used to import pandas and the run
    # modules, about a second, and start the local workers' fork server before reading the file)
    bad = tmp_path / "bad_search.yaml"
    bad.write_text("runs: -1\n")
    watched = HEAVY + ("libsumo", "osqp")
    done = subprocess.run([sys.executable, "-c", _PROBE, ",".join(watched), "search", str(bad),
                           "--out", str(tmp_path / "out")],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert json.loads(done.stdout.strip().splitlines()[-1]) == {"code": 2, "loaded": []}
    assert "bad_search.yaml: runs: must be >= 1 (got -1)" in done.stderr
    assert "Traceback" not in done.stderr and not (tmp_path / "out").exists()


def test_estimate_reports_a_missing_directory_before_loading_runs_or_workers(tmp_path):
    # `cosim estimate` of a mistyped DIR says so at once: no pandas, no run modules, and no
    # fork server started for workers it will never use (it used to do all three first)
    probe = _PROBE.replace('print(json.dumps({"code": code,',
                           'import multiprocessing.forkserver as fs\n'
                           'print(json.dumps({"server": fs._forkserver._forkserver_pid is not None, '
                           '"code": code,')
    watched = HEAVY + ("libsumo", "osqp")
    done = subprocess.run([sys.executable, "-c", probe, ",".join(watched), "estimate",
                           str(tmp_path / "no_such_search"), "--runs", "10"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    out = json.loads(done.stdout.strip().splitlines()[-1])
    assert out == {"server": False, "code": 2, "loaded": []}, out
    assert "no_such_search: not a search directory (it does not exist)" in done.stderr
    assert "Traceback" not in done.stderr


_PLUGIN_PROBE = """
import json, sys
from cosim.cli import entry
sys.argv = ["cosim", *sys.argv[1:]]
code = entry()
from pydantic.plugin import _loader
print(json.dumps({"code": code, "scanned": _loader._plugins is not None}))
"""


def test_the_command_skips_pydantic_plugin_discovery_unless_asked(tmp_path):
    # the scan of every installed distribution's entry points is skipped (about 20 ms of each
    # command); a PYDANTIC_DISABLE_PLUGINS of the user's own is kept and the scan then happens
    scn = str(ROOT / "scenarios" / "seed_oncoming_car.yaml")
    env = {k: v for k, v in os.environ.items() if k != "PYDANTIC_DISABLE_PLUGINS"}
    for user, scanned in ((None, False), ("some_plugin", True)):
        e = env if user is None else {**env, "PYDANTIC_DISABLE_PLUGINS": user}
        done = subprocess.run([sys.executable, "-c", _PLUGIN_PROBE, "validate", scn], cwd=tmp_path,
                              capture_output=True, text=True, timeout=300, env=e)
        assert json.loads(done.stdout.strip().splitlines()[-1]) == {"code": 0, "scanned": scanned}


def _short(tmp_path: Path, name: str = "seed_oncoming_car.yaml") -> Path:
    data = yaml.safe_load((ROOT / "scenarios" / name).read_text())
    data["simulation"]["duration"] = 2.0
    path = tmp_path / "short.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_run_without_figures_imports_no_tables_plots_or_cluster(tmp_path):
    out = _probe(["run", str(_short(tmp_path)), "--out", str(tmp_path / "run")], HEAVY, tmp_path)
    assert out["code"] == 0
    assert out["loaded"] == []
    assert (tmp_path / "run" / "summary.json").is_file()     # the run did run


_WORKER = """
import json, sys
import yaml
from cosim.batch.run_guard import run_scenario_data
summary = run_scenario_data(yaml.safe_load(open(sys.argv[2])), "short.yaml")
print(json.dumps({"outcome": summary["outcome"], "loaded": sorted(
    m for m in sys.modules if m.split('.')[0] in sys.argv[1].split(','))}))
"""


def test_a_batch_run_imports_no_tables_plots_or_cluster(tmp_path):
    done = subprocess.run([sys.executable, "-c", _WORKER, ",".join(HEAVY), str(_short(tmp_path))],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout.strip().splitlines()[-1])
    assert out["outcome"] != "error"
    assert out["loaded"] == []


_COORDINATOR = """
import json, sys, threading
import cosim.batch.command, cosim.batch.runner
before = sorted(m for m in ("pandas", "pyarrow", "scipy") if m in sys.modules)
t = cosim.batch.runner.start_imports(cosim.batch.runner.TABLE_MODULES)
t.join(120)
after = sorted(m for m in ("pandas", "pyarrow", "scipy") if m in sys.modules)
print(json.dumps({"before": before, "after": after}))
"""


def test_a_batch_imports_its_tables_modules_while_its_workers_run(tmp_path):
    """The batch's own process starts its workers before pandas, pyarrow and scipy are imported
    (about a second and a half): its command modules import none of them, and the thread it
    starts with the workers does (cosim/batch/runner.py start_imports)."""
    done = subprocess.run([sys.executable, "-c", _COORDINATOR], cwd=tmp_path, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout.strip().splitlines()[-1]) == {
        "before": [], "after": ["pandas", "pyarrow", "scipy"]}
