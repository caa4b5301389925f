"""A batch worker keeps its SUMO open and loads each run into it (libsumo.load,
cosim/sumo_sim.py keep_sumo_between_runs): the runs must be exactly those of a fresh start."""
from __future__ import annotations

import json
from pathlib import Path

import libsumo
import pytest
import yaml

from cosim.runner import run_scenario
from cosim.scenario import parse_scenario
from cosim.sumo_sim import keep_sumo_between_runs
from tests.conftest import ROOT

TIMING = ("wall_time_s", "plan_ms_median", "plan_ms_max", "plan_ms_p99")


def _scenario(name: str, duration: float):
    data = yaml.safe_load((ROOT / "scenarios" / name).read_text())
    data["simulation"]["duration"] = duration
    return parse_scenario(data, name)


def _files(d: Path) -> dict:
    summary = {k: v for k, v in json.loads((d / "summary.json").read_text()).items()
               if k not in TIMING}
    return {"trace": (d / "trace.csv").read_bytes(), "traffic": (d / "traffic.csv").read_bytes(),
            "summary": summary}


def _run(scn, out: Path, driver: str | None = None) -> dict:
    out.mkdir()
    return run_scenario(scn, out, driver=driver)


@pytest.fixture
def loads(monkeypatch):
    """Counts libsumo.load calls; SUMO closed before and after the test."""
    calls = []
    real = libsumo.load
    monkeypatch.setattr(libsumo, "load", lambda args: (calls.append(args), real(args))[1])
    keep_sumo_between_runs(False)
    yield calls
    keep_sumo_between_runs(False)


@pytest.mark.parametrize("name,driver", [("seed_oncoming_car.yaml", "planner"),
                                         ("oncoming_stream.yaml", "sumo")])
def test_a_run_loaded_into_a_kept_sumo_is_the_fresh_run(tmp_path, loads, name, driver):
    scn, other = _scenario(name, 20.0), _scenario("brake_during_pass_oncoming.yaml", 8.0)
    _run(scn, tmp_path / "fresh", driver=driver)           # start ... close
    assert loads == []
    keep_sumo_between_runs(True)
    _run(other, tmp_path / "other")                       # start, kept open
    _run(scn, tmp_path / "loaded", driver=driver)         # load
    _run(scn, tmp_path / "again", driver=driver)          # load
    assert len(loads) == 2
    fresh = _files(tmp_path / "fresh")
    assert fresh["summary"]["outcome"] != "error"
    assert _files(tmp_path / "loaded") == fresh
    assert _files(tmp_path / "again") == fresh


def test_a_failed_load_falls_back_to_a_start(tmp_path, loads):
    scn = _scenario("seed_oncoming_car.yaml", 5.0)
    keep_sumo_between_runs(True)
    _run(scn, tmp_path / "a")
    libsumo.close()                  # as if a run had left SUMO closed
    s = _run(scn, tmp_path / "b")
    assert s["outcome"] != "error"
    assert _files(tmp_path / "b") == _files(tmp_path / "a")
