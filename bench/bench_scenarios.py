"""Whole closed-loop runs of the bundled scenarios, planner included: real-time factor.

    .venv/bin/python bench/bench_scenarios.py [--reps 5] [--against-sumo NAME] [NAME ...]

B. compares a whole run of our stack (planner, controllers, bicycle model) with the same run
with `--driver sumo`, SUMO driving the ego itself, interleaved in the same process (target:
seed_infinite_time at most 2.0x).
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from cosim.runner import Run, run_scenario  # noqa: E402
from cosim.scenario import load_scenario  # noqa: E402

DEFAULT = ["seed_single_reoptimisation", "seed_multiple_reoptimisation", "seed_infinite_time",
           "oncoming_wait", "oncoming_stream", "one_way_adjacent"]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("names", nargs="*", default=DEFAULT)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--against-sumo", nargs="*", default=["seed_infinite_time"])
    a = ap.parse_args()
    print(f"whole runs (network cached, SUMO start, planner, controllers, referee), median of {a.reps}")
    print(f"{'scenario':32s} {'sim s':>6} {'wall s':>7} {'x real time':>11} {'plans':>6} "
          f"{'plan ms median':>15} {'planner share':>13} {'outcome':>12}")
    for name in a.names:
        s = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
        run_scenario(s)                       # warm up: imports, network build
        walls, summ = [], None
        for _ in range(a.reps):
            t0 = time.perf_counter()
            summ = run_scenario(s)
            walls.append(time.perf_counter() - t0)
        wall = statistics.median(walls)
        plan_total = (summ["plan_ms_median"] or 0.0) * summ["plans"] / 1e3
        print(f"{name:32s} {summ['sim_time_s']:>6.0f} {wall:>7.3f} {summ['sim_time_s'] / wall:>11.0f} "
              f"{summ['plans']:>6} {summ['plan_ms_median'] or 0:>15.2f} {plan_total / wall:>13.2f} "
              f"{summ['outcome']:>12}")
    for name in a.against_sumo:
        against_sumo(name, a.reps)


def against_sumo(name: str, reps: int) -> None:
    s = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
    walls: dict[str, list[float]] = {"planner": [], "sumo": []}
    plan_s: list[float] = []              # the planner's own calls, per run with the planner
    for driver in walls:
        run_scenario(s, driver=driver)        # warm up
    for _ in range(reps):
        for driver, w in walls.items():
            summary, _, plans = Run(s, None if driver == "planner" else driver,
                                    keep_plan_trajectories=False).execute()
            w.append(summary["wall_time_s"])
            if driver == "planner":
                plan_s.append(sum(p.solve_ms for p in plans if p.solve_ms == p.solve_ms) / 1e3)
    med = {d: statistics.median(w) for d, w in walls.items()}
    planner = statistics.median(plan_s)
    print(f"\nB. {name}: run wall time (network, SUMO start, the loop), median of {reps} interleaved")
    print(f"  our stack (planner) {med['planner']:.3f} s, --driver sumo {med['sumo']:.3f} s: "
          f"{med['planner'] / med['sumo']:.2f}x   (target <= 2.0)")
    # the replans alone (every 2 s, report section 2.4) against the whole SUMO-driven run: when
    # they exceed it, the target cannot be met by the rest of the stack
    print(f"  of which the planner's calls {planner:.3f} s = {planner / med['sumo']:.2f}x the whole "
          f"--driver sumo run; the rest of our run {med['planner'] - planner:.3f} s = "
          f"{(med['planner'] - planner) / med['sumo']:.2f}x")

if __name__ == "__main__":
    main()
