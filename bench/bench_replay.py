"""Our own per-step work on its own: a run's SUMO readings (and planner results) replayed.

A closed-loop run is recorded once: every step's context-subscription result and every
planner call's PlanResult. Then our per-step code runs again on the recording, without SUMO
and without the planner: the snapshot (subscription to columns), the driving stack (mode
logic, reference, controllers, guard, replan triggers, a plan's set-up), the bicycle model, the
referee and the records (run files where asked). The ego follows the same states as in the run
(nothing it computes feeds back into the readings except through SUMO), so the work is that of
the run. Bare SUMO stepping of the same traffic is measured in the same process as the baseline
of the ratio (bench_loop's `bare_sumo`).

`bench_loop.py`'s "ours" is loop minus pushed, the difference of two noisy wall times, and it
also holds what running beside SUMO costs our code (SUMO's step leaves the caches cold). This
one is the work alone, the minimum of many repetitions: steadier on a loaded machine, and lower.

    .venv/bin/python bench/bench_replay.py [--reps 15] [--duration 30]
"""
from __future__ import annotations

import argparse
import copy
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from bench_loop import bare_sumo, scenario  # noqa: E402

import cosim.sumo_sim as sumo_sim  # noqa: E402
from cosim.plan_record import PlanRecord  # noqa: E402
from cosim.recorder import RunRecorder  # noqa: E402
from cosim.referee import Referee  # noqa: E402
from cosim.runner import Run, make_agent  # noqa: E402
from cosim.scenario import load_scenario  # noqa: E402
from cosim.trace_log import TraceLog  # noqa: E402
from cosim.traffic_log import TrafficLog  # noqa: E402
from ego.vehicle import vehicle_params  # noqa: E402


def record(s) -> tuple[list[dict], list]:
    """(every step's subscription result, every PlanResult) of one run of `s`."""
    raws: list[dict] = []
    read = sumo_sim.SumoSim.read_context

    def keep(self):
        raws.append(read(self))
        return raws[-1]
    sumo_sim.SumoSim.read_context = keep
    try:
        traffic = TrafficLog(Path(tempfile.mkdtemp()) / "traffic.csv")   # lane ids subscribed
        _, _, plans = Run(s, None, traffic, keep_plan_trajectories=True).execute()
    finally:
        sumo_sim.SumoSim.read_context = read
    return raws, plans


class Replayed(sumo_sim.SumoSim):
    """The recorded readings in order; the ego's pushes go nowhere."""

    def __init__(self, raws: list[dict], ego_length: float):   # noqa: D107 - no SUMO started
        self.raws, self.k, self.lane_ids, self.ego_length = raws, 0, True, ego_length

    def read_context(self) -> dict:
        self.k += 1
        return self.raws[self.k - 1]

    def push_ego(self, x: float, y: float, psi: float, speed: float) -> None:
        pass

    def ego_collisions(self) -> list[tuple[str, str]]:
        return []


class Recorded:
    """The planner's recorded results, call by call."""

    def __init__(self, plans: list) -> None:
        self.plans = iter(plans)

    def plan(self, t, state, traffic, previous):
        return copy.copy(next(self.plans))


def replay(s, raws: list[dict], plans: list, files: bool) -> float:
    """Seconds per step of our code on the recording."""
    p = vehicle_params(s.ego.vehicle, **s.ego.overrides())
    d = Path(tempfile.mkdtemp(prefix="bench_replay_"))
    log = PlanRecord(d / "plans.csv" if files else None)
    agent = make_agent(s, "planner", p, log, False)
    if s.planner.enabled:
        agent.driver.planner = Recorded(plans)
    rec = RunRecorder(Referee(s.road.lane_width, p.length, p.width, s.simulation.step), log,
                      TraceLog(d / "trace.csv") if files else None,
                      TrafficLog(d / "traffic.csv") if files else None)
    sim = agent.sim = Replayed(raws, p.length)
    dt, steps = s.simulation.step, len(raws) - 1
    t0 = time.perf_counter()
    for k in range(steps):
        t = k * dt
        seen = sim.read(t)
        assert seen is not None
        rec.step(t, seen, agent.drive(t, seen))
        rec.moved(agent.move(t))
    return (time.perf_counter() - t0) / steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=15)
    ap.add_argument("--duration", type=float, default=30.0)
    a = ap.parse_args()
    seed = load_scenario(ROOT / "scenarios" / "seed_infinite_time.yaml")
    cases = [("5 vehicles over 10 km (about 1 in range), no planner", scenario(5, a.duration), False),
             ("500 vehicles over 10 km (about 50 in range), no planner", scenario(500, a.duration), False),
             ("seed_infinite_time.yaml, planner replayed", seed, False),
             ("seed_infinite_time.yaml, planner replayed, run files written", seed, True)]
    print(f"our per-step work replayed on a recorded run, min of {a.reps}; bare: SUMO stepping the")
    print("same traffic with the ego a plain SUMO car, median of 3 (bench_loop.py), same process")
    print(f"{'case':62s} {'ours us':>8} {'bare us':>8} {'ours/bare':>9}")
    for title, s, files in cases:
        raws, plans = record(s)
        ours = min(replay(s, raws, plans, files) for _ in range(a.reps))
        bare = sorted(bare_sumo(s, s.steps) / s.steps for _ in range(3))[1]
        print(f"{title:62s} {ours * 1e6:8.1f} {bare * 1e6:8.1f} {ours / bare:9.2f}")


if __name__ == "__main__":
    main()
