"""Where the time goes: the share of each stage in one closed-loop step and in one replan.

    .venv/bin/python bench/bench_profile.py [--reps 3] [--duration 60]

A. One step: whole runs with every stage's function wrapped by a timer (exclusive time: a
   stage's time without the stages it calls), in µs per step; `loop and glue` is the run's
   unwrapped time per step less every stage (the wrappers' own cost is measured and taken off).
   Cases: bench_loop's traffic without planner (5 vehicles, about 1 in range; 500 vehicles,
   about 50 in range) and scenarios/seed_infinite_time.yaml with the planner.
B. One replan: the planner's own stage timings (PlanResult.timings) over every call of the
   seed scenarios, and the functions with the most own time inside plan() (cProfile: its
   overhead inflates Python against C, so read the ranking, not the absolute times).
"""
from __future__ import annotations

import argparse
import cProfile
import math
import pstats
import statistics
import sys
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

import libsumo  # noqa: E402
from bench_loop import scenario as spread  # noqa: E402

import cosim.recorder  # noqa: E402
import cosim.referee  # noqa: E402
import cosim.sumo_sim  # noqa: E402
import ego.bicycle  # noqa: E402
import ego.controllers  # noqa: E402
import ego.driver  # noqa: E402
import ego.safety  # noqa: E402
from cosim.plan_record import PlanRecord  # noqa: E402
from cosim.runner import Run  # noqa: E402
from cosim.scenario import load_scenario  # noqa: E402
from cosim.trace_log import TraceLog  # noqa: E402
from cosim.traffic_log import TrafficLog  # noqa: E402
from ego.planner.planner import OvertakePlanner  # noqa: E402

# (stage, object, attribute): the function of each stage (SUMO's first, then ours)
STAGES = [
    ("SUMO step", libsumo, "simulationStep"),
    ("SUMO push (setSpeed, moveToXY)", libsumo.vehicle, "setSpeed"),
    ("SUMO push (setSpeed, moveToXY)", libsumo.vehicle, "moveToXY"),
    ("SUMO subscription read", libsumo.vehicle, "getContextSubscriptionResults"),
    ("SUMO collisions and ego queries", libsumo.simulation, "getCollisions"),
    ("SUMO collisions and ego queries", libsumo.vehicle, "getLeader"),
    ("SUMO collisions and ego queries", libsumo.vehicle, "getAcceleration"),
    ("snapshot (subscription to columns)", cosim.sumo_sim, "context_columns"),
    ("read (ego pose, lanes, collisions)", cosim.sumo_sim.SumoSim, "read"),
    ("planner", OvertakePlanner, "plan"),
    ("find leader", ego.driver, "find_leader"),
    ("guard", ego.safety.SafetyMonitor, "guard"),
    ("replan triggers", ego.safety.SafetyMonitor, "trigger"),
    ("controllers", ego.controllers.LateralController, "update"),
    ("controllers", ego.controllers.CruiseControl, "update"),
    ("driver (mode logic, reference)", ego.driver.EgoDriver, "step"),
    ("bicycle model", ego.bicycle, "step"),
    ("referee", cosim.referee.Referee, "update"),
    ("run files", TraceLog, "add"),
    ("run files", TrafficLog, "add"),
    ("run files", PlanRecord, "__call__"),
    ("recorder (peaks)", cosim.recorder.RunRecorder, "step"),
]
SUMO = {name for name, _, _ in STAGES if name.startswith("SUMO")}


class Clock:
    """Exclusive time per stage of wrapped functions."""

    def __init__(self) -> None:
        self.total: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)
        self._stack: list[float] = []
        self._saved: list[tuple] = []

    def wrap(self, fn, name: str):
        total, calls, stack, perf = self.total, self.calls, self._stack, time.perf_counter

        def timed(*a, **k):
            t0 = perf()
            stack.append(0.0)
            try:
                return fn(*a, **k)
            finally:
                dt = perf() - t0
                total[name] += dt - stack.pop()
                if stack:
                    stack[-1] += dt
                calls[name] += 1
        return timed

    def install(self) -> None:
        for name, obj, attr in STAGES:
            if not hasattr(obj, attr):
                continue
            fn = obj.__dict__[attr] if isinstance(obj, type) else getattr(obj, attr)
            self._saved.append((obj, attr, fn))
            raw = fn.__func__ if isinstance(fn, staticmethod) else fn
            timed = self.wrap(raw, name)
            setattr(obj, attr, staticmethod(timed) if isinstance(fn, staticmethod) else timed)

    def remove(self) -> None:
        for obj, attr, fn in reversed(self._saved):
            setattr(obj, attr, fn)
        self._saved.clear()


def timer_cost() -> tuple[float, float]:
    """(inside, outside): seconds a timer adds to one call, within the time it records and
    beyond it (measured on a call that does nothing, best of 5)."""
    best = (math.inf, math.inf)
    g = lambda: None                                 # noqa: E731
    n = 100_000
    for _ in range(5):
        clock = Clock()
        f = clock.wrap(g, "x")
        t0 = time.perf_counter()
        for _ in range(n):
            f()
        t1 = time.perf_counter()
        for _ in range(n):
            g()
        t2 = time.perf_counter()
        inside = clock.total["x"] / n
        outside = max(0.0, ((t1 - t0) - (t2 - t1)) / n - inside)
        best = min(best, (inside, outside))
    return best


def run_once(s, driver: str | None, files: Path | None) -> float:
    trace = TraceLog(files / "trace.csv") if files else None
    traffic = TrafficLog(files / "traffic.csv") if files else None
    plans = PlanRecord(files / "plans.csv" if files else None)
    t0 = time.perf_counter()
    Run(s, driver, traffic, keep_plan_trajectories=False, trace=trace, plans=plans).execute()
    return time.perf_counter() - t0


def step_profile(s, driver: str | None, reps: int, files: Path | None,
                 overhead: tuple[float, float]):
    """(µs per step by stage, unwrapped µs per step): medians over `reps` runs. Everything
    comes from the timed run itself (the machine's load changes between runs): each stage
    less the timer's own time per call, `loop and glue` the run less every stage and less the
    timers' time around the calls."""
    inside, outside = overhead
    run_once(s, driver, files)                     # warm up (imports, network, first solves)
    plain, stages = [], defaultdict(list)
    steps = s.steps + 1
    for _ in range(reps):
        plain.append(run_once(s, driver, files))
        clock = Clock()
        clock.install()
        try:
            wall = run_once(s, driver, files)
        finally:
            clock.remove()
        own = {k: max(0.0, v - clock.calls[k] * inside) for k, v in clock.total.items()}
        for name, v in own.items():
            stages[name].append(v / steps * 1e6)
        calls = sum(clock.calls.values())
        glue = wall - sum(own.values()) - calls * (inside + outside)
        stages["loop and glue"].append(max(0.0, glue) / steps * 1e6)
    per = {k: statistics.median(v) for k, v in stages.items()}
    return per, statistics.median(plain) / steps * 1e6


def print_step(title: str, per: dict, total: float) -> None:
    ours = {k: v for k, v in per.items() if k not in SUMO}
    sumo = {k: v for k, v in per.items() if k in SUMO}
    timed = sum(per.values())
    print(f"\n{title}: {total:.1f} us per step without timers; timed: SUMO "
          f"{sum(sumo.values()):.1f} us, ours {sum(ours.values()):.1f} us")
    print(f"  {'stage':38s} {'us/step':>8} {'share':>6}")
    for group in (sumo, ours):
        for k, v in sorted(group.items(), key=lambda kv: -kv[1]):
            print(f"  {k:38s} {v:8.1f} {100 * v / timed:5.1f}%")


def replan_profile(names: list[str]) -> None:
    """Planner stages over every call of the runs, and cProfile of plan()."""
    shares = defaultdict(list)
    prof = cProfile.Profile()
    orig = OvertakePlanner.plan

    def profiled(self, *a, **k):
        prof.enable()
        try:
            return orig(self, *a, **k)
        finally:
            prof.disable()
    OvertakePlanner.plan = profiled
    try:
        for name in names:
            s = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
            _, _, plans = Run(s, None, keep_plan_trajectories=False).execute()
            for p in plans:
                if p.status != "solved" or not p.timings:
                    continue
                staged = sum(p.timings.values())
                for k, v in p.timings.items():
                    shares[k].append(v)
                shares["other (fallback, result)"].append(max(p.solve_ms - staged, 0.0))
                shares["plan()"].append(p.solve_ms)
    finally:
        OvertakePlanner.plan = orig
    total = statistics.median(shares.pop("plan()"))
    print(f"\nB. One replan (calls that solved a QP, {len(next(iter(shares.values())))} calls of "
          f"{', '.join(names)}): median {total:.2f} ms")
    print(f"  {'stage':38s} {'ms':>8} {'share':>6}")
    for k, v in sorted(shares.items(), key=lambda kv: -statistics.median(kv[1])):
        m = statistics.median(v)
        print(f"  {k:38s} {m:8.3f} {100 * m / total:5.1f}%")
    st = pstats.Stats(prof)
    rows = [(v[2], f"{Path(f).name}:{fn}") for (f, _, fn), v in st.stats.items()]
    own = sum(r[0] for r in rows)
    print("  functions with the most own time inside plan() (cProfile):")
    for t, name in sorted(rows, reverse=True)[:12]:
        print(f"    {name:56s} {100 * t / own:5.1f}%")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--duration", type=float, default=60.0)
    a = ap.parse_args()
    overhead = timer_cost()
    print(f"A. One step: exclusive time per stage, median of {a.reps} runs (a timer's own "
          f"{sum(overhead) * 1e6:.2f} us per call taken off)")
    import tempfile
    cases = [("5 vehicles over 10 km (about 1 in range), no planner", spread(5, a.duration), None),
             ("500 vehicles over 10 km (about 50 in range), no planner", spread(500, a.duration), None)]
    seed = load_scenario(ROOT / "scenarios" / "seed_infinite_time.yaml")
    cases += [("seed_infinite_time.yaml, planner, run files written", seed, "planner"),
              ("seed_infinite_time.yaml, --driver sumo, run files written", seed, "sumo")]
    with tempfile.TemporaryDirectory(prefix="bench_profile_") as tmp:
        for title, s, driver in cases:
            files = Path(tmp) if driver else None
            per, total = step_profile(s, driver, a.reps, files, overhead)
            print_step(title, per, total)
    replan_profile(["seed_infinite_time", "seed_multiple_reoptimisation", "oncoming_stream"])


if __name__ == "__main__":
    main()
