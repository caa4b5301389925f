"""Closed-loop cost without the planner, against bare SUMO stepping of the same traffic.

Prints, per traffic size: the real-time factor of the closed loop, the wall time per step of
bare SUMO stepping (same network, same vehicles, the ego a plain SUMO car) and of our loop,
their ratio, and our own per-step cost (loop minus bare). Both are measured in the same run,
interleaved, median of several repetitions.

    .venv/bin/python bench/bench_loop.py [--vehicles 5 50 500] [--duration 60] [--reps 5]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from cosim.runner import Run  # noqa: E402
from cosim.scenario import parse_scenario  # noqa: E402
from cosim.sumo_sim import SumoSim  # noqa: E402
from cosim.traffic import initial_spawns  # noqa: E402
from sumo_net import build_network  # noqa: E402


def scenario(n: int, duration: float):
    """n surrounding vehicles on a 10 km two-way road: a slow leader, then alternately
    oncoming and same-lane cars spread over the road (most of them far from the ego)."""
    traffic = [{"id": "lead", "lane": "ego", "x": 200.0, "speed": 15.0}]
    spacing = 9000.0 / max(n - 1, 1)
    for i in range(1, n):
        lane = "left" if i % 2 else "ego"
        x = 300.0 + i * spacing if lane == "left" else 400.0 + i * spacing
        traffic.append({"id": f"v{i}", "lane": lane, "x": min(x, 9990.0 - (i % 7)), "speed": 15.0,
                        "driver": "sumo"})
    data = {
        "name": f"bench-loop-{n}",
        "road": {"layout": "two_way", "length": 10000.0, "lane_width": 3.5, "speed_limit": 25.0},
        "simulation": {"duration": duration, "step": 0.05, "seed": 1},
        "ego": {"x": 100.0, "speed": 20.0, "set_speed": 22.0, "sensor_range": 1000.0},
        "planner": {"enabled": False},
        "traffic": traffic,
    }
    return parse_scenario(data, "<bench>")


def far_scenario(n_far: int, duration: float):
    """5 vehicles near the ego and n_far more beyond its sensor range on a 10 km one-way road
    (two lanes, +x): SUMO moves them all, only the near ones reach our code."""
    traffic = [{"id": "lead", "lane": "ego", "x": 200.0, "speed": 15.0}]
    traffic += [{"id": f"n{i}", "lane": "left", "x": 150.0 + 100.0 * i, "speed": 15.0, "driver": "sumo"}
                for i in range(4)]
    per_lane = (n_far + 1) // 2
    spacing = 7000.0 / max(per_lane, 1)
    for i in range(n_far):
        lane = "ego" if i % 2 == 0 else "left"
        traffic.append({"id": f"far{i}", "lane": lane, "x": 3000.0 + (i // 2) * spacing, "speed": 15.0,
                        "driver": "sumo", "lane_changes": False})
    data = {
        "name": f"bench-loop-far-{n_far}",
        "road": {"layout": "one_way", "length": 10000.0, "lane_width": 3.5, "speed_limit": 25.0},
        "simulation": {"duration": duration, "step": 0.05, "seed": 1},
        "ego": {"x": 100.0, "speed": 20.0, "set_speed": 22.0, "sensor_range": 1000.0},
        "planner": {"enabled": False},
        "traffic": traffic,
    }
    return parse_scenario(data, "<bench>")


def bare_sumo(s, steps: int, pushed: bool = False) -> float:
    """SUMO stepping the same traffic. pushed=False: the ego is a plain SUMO car (bare SUMO);
    pushed=True: the ego is pushed along a straight line with setSpeed + moveToXY and read with
    the context subscription, the SUMO-side work of the co-simulation without any of our code."""
    net = build_network(s.road.geometry())
    sim = SumoSim(str(net), s.road.layout, s.road.length, s.simulation.step, s.simulation.seed,
                  s.road.speed_limit, lane_ids=False)     # the closed loop's subscription
    with sim:
        for sp in initial_spawns(s, 4.63):
            sim.add_vehicle(sp.id, sp.lane, sp.x, sp.speed, sp.length, sp.width, sp.driver, sp.depart)
        if pushed:
            sim.add_ego(s.ego.x, -1.75, 0.0, s.ego.speed, 4.63, 1.87, s.ego.sensor_range)
        else:
            sim.add_ego_sumo_driven(s.ego.x, s.ego.speed, s.ego.set_speed, 4.63, 1.87, 1.0)
        sim.step()
        x, v, dt = s.ego.x, s.ego.speed, s.simulation.step
        t0 = time.perf_counter()
        for _ in range(steps):
            if pushed:
                x += v * dt
                sim.push_ego(x, -1.75, 0.0, v)
                sim.read_context()
            sim.step()
        return time.perf_counter() - t0


def closed_loop(s) -> tuple[float, dict]:
    """(wall seconds of the loop's steps, summary): timed from the end of the first step to the
    end of the last, so the network, SUMO's start and close are not counted, as in bare_sumo."""
    stamps: list[float] = []
    summary, rec, _ = Run(s, on_step=lambda k: stamps.append(time.perf_counter())).execute()
    per_step = (stamps[-1] - stamps[0]) / max(len(stamps) - 1, 1)
    return per_step * s.steps, summary


def measure(s, reps: int) -> tuple[float, float, float]:
    """(bare, pushed, loop) wall seconds per step, medians of interleaved repetitions."""
    steps = s.steps
    closed_loop(s)                           # warm up: network build, imports
    bare, pushed, loop = [], [], []
    for _ in range(reps):
        bare.append(bare_sumo(s, steps))
        pushed.append(bare_sumo(s, steps, pushed=True))
        loop.append(closed_loop(s)[0])
    med = statistics.median
    return med(bare) / steps, med(pushed) / steps, med(loop) / steps


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--vehicles", type=int, nargs="+", default=[5, 50, 500])
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--reps", type=int, default=5)
    a = ap.parse_args()
    dur = a.duration
    print(f"closed loop without planner, {dur:g} s simulated at 0.05 s, median of {a.reps}")
    print("bare: SUMO stepping the same traffic, the ego a plain SUMO car; pushed: the same with the")
    print("ego pushed (setSpeed + moveToXY) and read (context subscription) but none of our code;")
    print("ours = loop - pushed: our own per-step work (snapshot, referee, driver, model, records);")
    print("ours/bare: that work against bare SUMO stepping (targets: <= 1.0 with 5 vehicles,")
    print("<= 0.5 with about 50 in range). Per step of the loop, SUMO's start and close not counted")
    head = (f"{'vehicles':>8} {'RTF':>6} {'bare us':>8} {'pushed us':>10} {'loop us':>8} "
            f"{'loop/bare':>9} {'ours us':>8} {'ours/bare':>9}")

    def row(n, b, pu, lo):
        return (f"{n:>8} {0.05 / lo:>6.0f} {b * 1e6:>8.1f} {pu * 1e6:>10.1f} {lo * 1e6:>8.1f} "
                f"{lo / b:>9.2f} {(lo - pu) * 1e6:>8.1f} {(lo - pu) / b:>9.2f}")

    print("\nA. vehicles spread over a 10 km two-way road (sensor range 1000 m: about 10 % in range)")
    print(head)
    for n in a.vehicles:
        print(row(n, *measure(scenario(n, dur), a.reps)))
    print("\nB. 5 vehicles near the ego plus N far beyond its sensor range (10 km one-way road)")
    print(head.replace("vehicles", "   far N"))
    fixed5 = None
    for n in sorted(set([0] + [v for v in a.vehicles if v > 5])):
        b, pu, lo = measure(far_scenario(n, dur), a.reps)
        print(row(n, b, pu, lo))
        if n == 0:
            fixed5 = lo - b                   # everything the co-simulation adds to bare SUMO
        else:
            print(f"{'':>8} loop / (bare + co-simulation cost with 0 far) = {lo / (b + fixed5):.2f}"
                  "   (target <= 1.5)")


if __name__ == "__main__":
    main()
