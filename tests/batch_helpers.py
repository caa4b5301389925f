"""Shared pieces of the batch tests: a small base scenario and fake run functions.

The fake run functions live in an importable module so worker processes (forkserver, spawn,
Dask) can unpickle them by reference.
"""
from __future__ import annotations

import os
import time
from pathlib import Path

import yaml

from cosim.keys import SUMMARY_KEYS

BASE = {
    "name": "batch-test",
    "road": {"layout": "two_way", "length": 3000, "lane_width": 3.5, "speed_limit": 25.0},
    "simulation": {"duration": 10, "step": 0.05, "seed": 1},
    "ego": {"x": 100, "speed": 19.0, "set_speed": 22.0},
    "planner": {"horizon": 20, "replan_period": 2},
    "traffic": [
        {"id": "lead", "lane": "ego", "x": 150, "speed": 15.0, "driver": "constant"},
        {"id": "oncoming_car", "lane": "left", "x": 1500, "speed": 20.0, "driver": "constant"},
    ],
    "flows": [
        {"id": "oncoming", "lane": "left", "rate": 100, "speed": {"mean": 22, "std": 1.0}},
    ],
}


def write_base(dir: Path, data: dict | None = None, name: str = "base.yaml") -> Path:
    p = Path(dir) / name
    p.write_text(yaml.safe_dump(data or BASE, sort_keys=False), encoding="utf-8")
    return p


def write_batch(dir: Path, batch: dict, name: str = "batch.yaml") -> Path:
    p = Path(dir) / name
    p.write_text(yaml.safe_dump(batch, sort_keys=False), encoding="utf-8")
    return p


def fake_summary(data: dict) -> dict:
    """A deterministic summary computed from the scenario dict alone."""
    lead = next((v for v in data.get("traffic", []) if v["id"] == "lead"), {"speed": 0.0})
    onc = next((v for v in data.get("traffic", []) if v["id"] == "oncoming_car"), {"x": 0.0})
    seed = data["simulation"]["seed"]
    gap = float(onc["x"]) - 100.0
    outcome = "overtake" if gap > 900 and lead["speed"] < 16.5 else "no_overtake"
    if gap < 500:
        outcome = "collision"
    s = {k: 0 for k in SUMMARY_KEYS}
    s.update(scenario=data["name"], outcome=outcome, overtakes=int(outcome == "overtake"),
             collisions=int(outcome == "collision"), sumo_collisions=0,
             min_gap_m=gap / 100.0, min_ttc_s=(None if gap > 2000 else gap / 40.0),
             time_in_left_lane_s=(5.0 if outcome == "overtake" else 0.0) + (seed % 7) / 10,
             plans=5, plan_failures=0, plan_ms_median=3.0, plan_ms_max=9.0,
             sim_time_s=float(data["simulation"]["duration"]), wall_time_s=0.01, seed=seed)
    return s


def fake_run(data: dict, source: str) -> dict:
    return fake_summary(data)


def misbehaving_run(data: dict, source: str) -> dict:
    """Like fake_run, but the description says how to fail: RAISE, KILL, SEGV, HANG, SLOW."""
    what = data.get("description", "")
    lead = next((v for v in data.get("traffic", []) if v["id"] == "lead"), {})
    if not what:
        what = {13.0: "RAISE", 14.0: "KILL", 15.0: "HANG"}.get(lead.get("speed"), "")
    if what == "RAISE":
        raise RuntimeError("the planner exploded")
    if what == "KILL":
        os._exit(3)
    if what == "SEGV":
        import ctypes
        ctypes.string_at(0)
    if what == "HANG":
        time.sleep(3600)
    return fake_summary(data)


def pid_run(data: dict, source: str) -> dict:
    s = fake_summary(data)
    s["worker_pid"] = os.getpid()
    time.sleep(0.05)
    return s


_ACTIVE = [0]


def overlap_run(data: dict, source: str) -> dict:
    """Counts how many runs were active in this process at once (must stay 1)."""
    _ACTIVE[0] += 1
    try:
        time.sleep(0.1)
        s = fake_summary(data)
        s["overlap"] = _ACTIVE[0] - 1
        return s
    finally:
        _ACTIVE[0] -= 1


def slow_run(data: dict, source: str) -> dict:
    time.sleep(0.4)
    return fake_summary(data)


def real_or_kill(data: dict, source: str) -> dict:
    """The real closed-loop run, except that a lead speed of exactly 14.0 kills the process."""
    lead = next((v for v in data.get("traffic", []) if v["id"] == "lead"), {})
    if lead.get("speed") == 14.0:
        os._exit(9)
    from cosim.batch.run_guard import run_scenario_data
    return run_scenario_data(data, source)


class DiesOnUnpickle:
    """A run function whose unpickling kills the process: workers die before they are ready."""

    def __call__(self, data: dict, source: str) -> dict:
        return fake_summary(data)

    def __reduce__(self):
        return (os._exit, (5,))


def numpy_run(data: dict, source: str) -> dict:
    """fake_run with numpy scalars in the summary (as numeric code tends to return)."""
    import numpy as np
    s = fake_summary(data)
    s["plans"] = np.int64(s["plans"])
    s["min_gap_m"] = np.float32(s["min_gap_m"])
    s["extra_flag"] = np.bool_(True)
    return s


def fill_disk_after(monkeypatch, rows: int, journal: str = "runs.jsonl") -> None:
    """The disk fills up once `rows` rows of the journal are on it: every later fsync fails
    with ENOSPC, as on a full disk (monkeypatched os.fsync; undo with monkeypatch.undo())."""
    import errno
    real_fsync, seen = os.fsync, [0]

    def fsync(fd):
        if os.readlink(f"/proc/self/fd/{fd}").endswith(journal):
            seen[0] += 1
        if seen[0] > rows:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_fsync(fd)

    monkeypatch.setattr(os, "fsync", fsync)
