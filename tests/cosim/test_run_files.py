"""Run files written as the run goes: trace.csv, plans.csv and traffic.csv are streamed to disk
(none of them kept in memory, none at all in batch runs), byte for byte what pandas writes for
the same rows, and a run that fails leaves no partial file. Memory: a 3x longer run peaks
within a few MB."""
import csv
import io
import os

import pandas as pd
import yaml

from cosim import loop as loop_mod
from cosim.runner import run_scenario
from cosim.scenario import parse_scenario
from tests.conftest import make_scenario
from tests.proc_helpers import run_cosim


def test_traffic_csv_is_what_pandas_writes_for_its_rows(tmp_path):
    # a prefilled two-way stream, a scripted car and SUMO drivers: many ids, lanes and floats
    s = parse_scenario(make_scenario(
        simulation={"duration": 20, "step": 0.05, "seed": 5},
        ego={"x": 100, "speed": 20.0, "set_speed": 22.0},
        traffic=[{"id": "lead", "lane": "ego", "x": 180, "speed": 14.3,
                  "speed_changes": [{"at": 3, "speed": 9.7, "accel": 1.1}]}],
        flows=[{"id": "onc", "lane": "left", "rate": 900, "speed": {"mean": 21, "std": 2}},
               {"id": "behind", "lane": "ego", "rate": 300, "speed": 23.1, "prefill": False}]),
        "test.yaml")
    run_scenario(s, tmp_path)
    written = (tmp_path / "traffic.csv").read_bytes()
    rows = list(csv.reader(io.StringIO(written.decode())))
    header, body = rows[0], rows[1:]
    assert header == ["t", "id", "x", "y", "speed", "lane", "sumo_lane"] and len(body) > 5000
    assert len({r[1] for r in body}) > 20
    frame = pd.DataFrame([(float(t), i, float(x), float(y), float(v), ln, sl)
                          for t, i, x, y, v, ln, sl in body], columns=header)
    assert frame.to_csv(index=False, float_format=None, lineterminator="\n").encode() == written


def test_trace_and_plans_csv_are_what_pandas_writes_for_their_rows(tmp_path):
    """The ego's rows (floats, NaN-free here, modes) and the planner's rows (booleans, empty
    codes and orders, reasons with commas and quotes) round-trip through pandas to the same
    bytes; the summary's plan figures agree with plans.csv."""
    s = parse_scenario(make_scenario(
        simulation={"duration": 30, "step": 0.05, "seed": 3},
        ego={"x": 100, "speed": 20.0, "set_speed": 22.0}, planner={},
        traffic=[{"id": "lead", "lane": "ego", "x": 160, "speed": 15.0}],
        flows=[{"id": "onc", "lane": "left", "rate": 400, "speed": 20.0}]), "test.yaml")
    summary = run_scenario(s, tmp_path)
    for name, dtypes in (("trace.csv", {"mode": str}),
                         ("plans.csv", {"status": str, "reason": str, "code": str,
                                        "trigger": str, "order": str})):
        written = (tmp_path / name).read_bytes()
        frame = pd.read_csv(io.BytesIO(written), dtype=dtypes, keep_default_na=False,
                            na_values={c: [""] for c in ("solve_ms",)})
        again = frame.to_csv(index=False, float_format=None, lineterminator="\n").encode()
        assert again == written, name
    trace = pd.read_csv(tmp_path / "trace.csv")
    assert len(trace) == 601 and set(trace["mode"]) <= {"overtake", "follow", "cruise"}
    plans = pd.read_csv(tmp_path / "plans.csv", keep_default_na=False)
    assert len(plans) == summary["plans"] > 5
    assert summary["plan_failures"] == int((plans["accepted"].astype(str) == "False").sum())
    assert summary["event_replans"] == int((plans["trigger"] != "periodic").sum())
    assert abs(summary["max_abs_accel_mps2"] - trace["accel_cmd"].abs().max()) < 1e-6


def test_a_run_that_fails_leaves_no_partial_files(monkeypatch, tmp_path):
    def boom(*a, **k):
        raise RuntimeError("SUMO went away")

    monkeypatch.setattr(loop_mod.ClosedLoop, "run", boom)
    s = run_scenario(parse_scenario(make_scenario(), "test.yaml"), tmp_path)
    assert s["outcome"] == "error"
    # SUMO's messages are kept (they may say why), the streamed files are not
    assert sorted(os.listdir(tmp_path)) == ["summary.json", "sumo.log"]


def long_scenario(minutes: float) -> dict:
    """bench/bench_soak.py's traffic: a leader, then a free lane, a prefilled oncoming stream
    on a 100 km road (about 5 vehicles in sensor range at any time)."""
    return {
        "name": "soak", "road": {"layout": "two_way", "length": 100_000.0, "lane_width": 3.5, "speed_limit": 25.0},
        "simulation": {"duration": minutes * 60, "step": 0.05, "seed": 1},
        "ego": {"x": 100.0, "speed": 20.0, "set_speed": 22.0},
        "traffic": [{"id": "lead", "lane": "ego", "x": 180.0, "speed": 18.0}],
        "flows": [{"id": "onc", "lane": "left", "rate": 200, "speed": {"mean": 22, "std": 1.5},
                   "driver": "sumo"}],
    }


def test_a_three_times_longer_run_peaks_within_a_few_mb(tmp_path):
    peaks = {}
    for minutes in (4, 12):
        f = tmp_path / f"soak{minutes}.yaml"
        f.write_text(yaml.safe_dump(long_scenario(minutes)))
        d = run_cosim(["run", f, "--out", tmp_path / f"out{minutes}"], timeout=600)
        assert d.returncode == 0, d.stderr
        peaks[minutes] = d.peak_mb
        rows = sum(1 for _ in open(tmp_path / f"out{minutes}" / "traffic.csv")) - 1
        assert rows > minutes * 60 * 20 * 3          # several vehicles in range every step
    # traffic rows kept in memory and written through pandas made it +50 MB; with the trace
    # and the plans streamed too, nothing per step or per call stays in memory
    assert peaks[12] - peaks[4] < 10, peaks
