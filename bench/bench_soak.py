"""Long runs: memory and per-step cost stay flat.

1. One long simulated run (default 1 h) with a slow leader and an oncoming flow, planner on:
   resident memory and wall time per step in windows of simulated time. The ratio of the last
   window's per-step cost to the first one's should stay near 1.
2. Many consecutive runs in one process (default 1000 short runs): resident memory after each
   hundred runs.

    .venv/bin/python bench/bench_soak.py [--hours 1] [--runs 1000]
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from cosim.runner import Run, run_scenario      # noqa: E402
from cosim.scenario import parse_scenario       # noqa: E402

PAGE = os.sysconf("SC_PAGE_SIZE")


def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * PAGE / 2**20


def long_scenario(duration: float):
    return parse_scenario({
        "name": "soak-long",
        "road": {"layout": "two_way", "length": 100_000.0, "lane_width": 3.5, "speed_limit": 25.0},
        "simulation": {"duration": duration, "step": 0.05, "seed": 1},
        "ego": {"x": 100.0, "speed": 20.0, "set_speed": 22.0},
        # a leader to overtake, then a free ego lane; the oncoming stream is prefilled, so the
        # number of vehicles on the 100 km road stays about constant (~rate / 3600 / v per m)
        "traffic": [{"id": "lead", "lane": "ego", "x": 180.0, "speed": 18.0}],
        "flows": [{"id": "onc", "lane": "left", "rate": 200, "speed": {"mean": 22, "std": 1.5},
                   "driver": "sumo", "prefill": True}],
    }, "<soak>")


def short_scenario(seed: int):
    return parse_scenario({
        "name": "soak-short",
        "road": {"layout": "two_way", "length": 2000.0, "lane_width": 3.5, "speed_limit": 25.0},
        "simulation": {"duration": 10.0, "step": 0.05, "seed": seed},
        "ego": {"x": 100.0, "speed": 19.44, "set_speed": 22.0},
        "traffic": [{"id": "lead", "lane": "ego", "x": 160.0, "speed": 15.0}],
        "flows": [{"id": "onc", "lane": "left", "rate": 300, "speed": 22, "driver": "sumo"}],
    }, "<soak>")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--window-s", type=float, default=600.0, help="simulated seconds per window")
    a = ap.parse_args()

    s = long_scenario(a.hours * 3600.0)
    per_window = int(round(a.window_s / s.simulation.step))
    marks = []

    import libsumo

    def on_step(k: int) -> None:
        if (k + 1) % per_window == 0:
            marks.append((k + 1, time.perf_counter(), rss_mb(), libsumo.vehicle.getIDCount()))

    t0, m0 = time.perf_counter(), rss_mb()
    summary, _, plans = Run(s, record_traffic=False, on_step=on_step,
                            keep_plan_trajectories=False).execute()
    print(f"long run: {a.hours:g} h simulated, outcome {summary['outcome']}, {len(plans)} planner calls, "
          f"wall {time.perf_counter() - t0:.1f} s")
    print(f"{'sim time (min)':>15} {'us/step':>9} {'RSS (MB)':>9} {'SUMO vehicles':>14}")
    prev_k, prev_t = 0, t0
    costs = []
    for k, t, m, nveh in marks:
        cost = (t - prev_t) / (k - prev_k) * 1e6
        costs.append(cost)
        print(f"{k * s.simulation.step / 60:>15.0f} {cost:>9.1f} {m:>9.1f} {nveh:>14}")
        prev_k, prev_t = k, t
    if costs:
        print(f"per-step cost, last window / first window: {costs[-1] / costs[0]:.2f}; "
              f"RSS {m0:.1f} MB before the run, growth from the first window to the last "
              f"{marks[-1][2] - marks[0][2]:+.1f} MB")

    print(f"\n{a.runs} consecutive 10 s runs in one process")
    print(f"{'runs':>6} {'RSS (MB)':>9}")
    base = None
    for i in range(1, a.runs + 1):
        run_scenario(short_scenario(i))
        if i % max(1, a.runs // 10) == 0:
            m = rss_mb()
            base = base if base is not None else m
            print(f"{i:>6} {m:>9.1f}")
    print(f"RSS growth from the first tenth to the end: {m - base:+.1f} MB")


if __name__ == "__main__":
    main()
