"""Planner benchmark: time per planner call.

A. Seed cases (no SUMO): replans every 2 s for 16 s with the ego exactly on the previous plan;
   per stage (situation, orders, solve, verify), against a bare warm-started osqp solve() of
   the accepted QP in the same run.
B. Traffic families, closed loop with SUMO: every planner call of the runs (periodic and
   event-triggered), its wall time, solver calls and iterations: median, p95, p99, max. The
   families are the oncoming-flow (a slow leader in Poisson oncoming streams of 100-600 veh/h),
   the adjacent (a one-way road with a stream in the left lane, 300-1200 veh/h) and the
   braking-leader (a leader braking at 2-6 m/s^2 while the ego closes in, an oncoming car
   600-1600 m ahead) families. Targets on a 2-core machine: p99 <= 20 ms, max <= 100 ms.

    .venv/bin/python bench/bench_planner.py [--runs 5] [--seeds 4]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "ego" / "planner"))

import osqp  # noqa: E402
import planner_cases as C  # noqa: E402
from last_qp import LastQP  # noqa: E402

from ego.planner import PlannerConfig  # noqa: E402

SEED_CASES = {
    # name: (layout, cars, config overrides); the seed case keeps the report's assumption, as
    # scenarios/seed_*.yaml do, so that its figures compare with earlier revisions'
    "seed (1 leader)": ("two_way", [C.leader()], C.REPORT_ASSUMPTION),
    # the same with the default: an unseen oncoming car at the detection range (one ramp more)
    "seed, default (unseen oncoming car)": ("two_way", [C.leader()], {}),
    "seed + oncoming far (ego first)": ("two_way", [C.leader(), C.oncoming(1000.0)], {}),
    "seed + oncoming 300 m (it passes first)": ("two_way", [C.leader(), C.oncoming(300.0)], {}),
    "seed + adjacent (one-way road)": ("one_way", [C.leader(), C.adjacent(100.0, 22.0)], {}),
}


def _bare(rec: LastQP, cfg: PlannerConfig, cache: dict) -> float:
    """The last QP in a separate osqp object: update + solve(), warm-started from that object's
    previous solution (OSQP's own warm start), in ms."""
    from ego.planner.qp import LethargyQP
    key, d, zbar = rec.last
    qp = LethargyQP(key)
    Px, q, Ax, l, u = qp.assemble(d, zbar, cfg)
    prob = cache.get(key)
    t0 = time.perf_counter()
    if prob is None:
        P = qp.P.copy()
        P.data = Px
        A = qp.A.copy()
        A.data = Ax
        prob = osqp.OSQP()
        prob.setup(P, q, A, l, u, verbose=False, eps_abs=cfg.solve.osqp_eps_abs,
                   eps_rel=cfg.solve.osqp_eps_rel, max_iter=cfg.solve.osqp_max_iter, polishing=cfg.solve.osqp_polish,
                   scaling=cfg.solve.osqp_scaling, adaptive_rho_interval=cfg.solve.osqp_adaptive_rho_interval)
        cache[key] = prob
        t0 = time.perf_counter()
    else:
        prob.update(Px=Px, Ax=Ax, q=q, l=l, u=u)
    prob.solve(raise_error=False)
    return (time.perf_counter() - t0) * 1e3


def seed_cases(runs: int) -> None:
    rec = LastQP()
    print("A. Seed cases: replans every 2 s for 16 s, the ego on the previous plan; ms per call,")
    print("   median / p95 over the warm calls (the first, cold call apart); bare = the accepted QP")
    print("   re-solved by a separate warm-started osqp object (update + solve); best = median over")
    print("   the replans of the fastest of the runs of each (steadier than the median on a loaded")
    print("   machine)")
    print(f"{'case':42s} {'calls':>5} {'plan()':>13} {'situation':>9} {'orders':>7} {'solve':>7} "
          f"{'verify':>7} {'iters':>6} {'bare':>6} {'plan/bare':>9} {'first':>7} {'best':>6} "
          f"{'bare':>6} {'plan/bare':>9}")
    for name, (layout, cars, ov) in SEED_CASES.items():
        rows, first, bare = [], [], []
        best: dict[int, list[float]] = {}       # replan k -> [fastest plan(), fastest bare]
        for _ in range(runs):
            cfg = PlannerConfig.from_flat(**ov)
            pl = C.planner(cfg, layout=layout)
            cache: dict = {}
            ego, prev = C.seed_ego(), None
            for k in range(9):
                t = 2.0 * k
                if prev is not None:
                    ego = C.ego_on(prev, t)
                r = pl.plan(t, ego, C.snapshot(t, C.propagate(cars, t)), prev)
                if r.status == "solved":
                    tm = r.timings
                    row = (r.solve_ms, tm["situation"], tm["orders"], tm["solve"], tm["verify"],
                           r.iterations)
                    (first if k == 0 else rows).append(row)
                    b = _bare(rec, cfg, cache)
                    if k > 0:
                        bare.append(b)
                        bk = best.setdefault(k, [np.inf, np.inf])
                        bk[0], bk[1] = min(bk[0], r.solve_ms), min(bk[1], b)
                if r.accepted:
                    prev = r.trajectory
        a = np.array(rows)
        med, p95 = np.median(a, axis=0), np.percentile(a, 95, axis=0)
        bp, bb = np.median(np.array(list(best.values())), axis=0)
        print(f"{name:42s} {len(a):5d} {med[0]:6.2f} / {p95[0]:5.2f} {med[1]:9.2f} {med[2]:7.2f} "
              f"{med[3]:7.2f} {med[4]:7.2f} {med[5]:6.0f} {np.median(bare):6.2f} "
              f"{med[0] / np.median(bare):9.1f} {np.median([f[0] for f in first]):7.1f} "
              f"{bp:6.2f} {bb:6.2f} {bp / bb:9.2f}")


def _family(name: str, seeds: int, rng: np.random.Generator) -> list[dict]:
    base = {
        "road": {"layout": "two_way", "length": 5000, "lane_width": 3.5, "speed_limit": 25.0},
        "ego": {"x": 100, "speed": 19.44, "set_speed": 24.0},
        "traffic": [{"id": "lead", "lane": "ego", "x": 160, "speed": 13.0, "driver": "constant"}],
    }
    out = []
    if name == "oncoming-flow":
        for rate in (100, 200, 300, 400, 500, 600):
            for s in range(seeds):
                out.append({**base, "name": f"onc{rate}", "simulation": {"duration": 90, "step": 0.05, "seed": s + 1},
                            "flows": [{"id": "oncoming", "lane": "left", "rate": rate,
                                       "speed": {"mean": 20, "std": 1.5}, "driver": "sumo"}]})
    elif name == "adjacent":
        for rate in (300, 600, 900, 1200):
            for s in range(seeds):
                out.append({"name": f"adj{rate}",
                            "road": {"layout": "one_way", "length": 5000, "lane_width": 3.5, "speed_limit": 30.0},
                            "simulation": {"duration": 40, "step": 0.05, "seed": s + 1},
                            "ego": {"x": 300, "speed": 19.44, "set_speed": 24.0},
                            "traffic": [{"id": "lead", "lane": "ego", "x": 360, "speed": 15.0, "driver": "constant"}],
                            "flows": [{"id": "adjacent", "lane": "left", "rate": rate,
                                       "speed": {"mean": 26, "std": 1.5}, "driver": "sumo",
                                       "lane_changes": False}]})
    else:
        d = yaml.safe_load((ROOT / "scenarios" / "brake_approach_oncoming.yaml").read_text())
        for s in range(6 * seeds):
            e = yaml.safe_load(yaml.safe_dump(d))
            e["simulation"]["seed"] = s + 1
            e["traffic"][0]["speed_changes"] = [{"at": float(rng.uniform(2, 12)),
                                                 "speed": float(rng.uniform(5, 14)),
                                                 "accel": float(rng.uniform(2, 6))}]
            e["traffic"][1]["x"] = float(100 + rng.uniform(600, 1600))
            out.append(e)
    return out


def traffic_families(seeds: int) -> None:
    from cosim.runner import Run
    from cosim.scenario import parse_scenario

    rng = np.random.default_rng(9)
    cfg = PlannerConfig()
    print()
    print("B. Traffic families, closed loop with SUMO: every planner call of the runs")
    print(f"   (iteration budget {cfg.solve.iteration_budget} per call, at most {cfg.solve.osqp_max_iter} per solve)")
    print(f"{'family':15s} {'runs':>4} {'calls':>6} {'median ms':>9} {'p95':>6} {'p99':>6} {'max':>6} "
          f"{'solves/call':>11} {'max solves':>10} {'iters p99':>9} {'events':>6} {'overtake':>8}")
    for fam in ("oncoming-flow", "adjacent", "braking"):
        cases = _family(fam, seeds, rng)
        ms, calls, iters, events, ok = [], [], [], 0, 0
        for d in cases:
            s = parse_scenario(d, d["name"])
            summ, _, plans = Run(s, None, keep_plan_trajectories=False).execute()
            ok += summ["outcome"] == "overtake"
            for p in plans:
                ms.append(p.solve_ms)
                calls.append(p.solver_calls)
                iters.append(p.iterations)
                events += p.trigger != "periodic"
        a = np.array(ms)
        print(f"{fam:15s} {len(cases):4d} {len(a):6d} {np.median(a):9.2f} {np.percentile(a, 95):6.2f} "
              f"{np.percentile(a, 99):6.2f} {a.max():6.1f} {np.mean(calls):11.2f} {max(calls):10d} "
              f"{np.percentile(iters, 99):9.0f} {events:6d} {ok / len(cases):8.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=5, help="repetitions of each seed case")
    ap.add_argument("--seeds", type=int, default=4, help="seeds per cell of each traffic family")
    args = ap.parse_args()
    t0 = time.perf_counter()
    seed_cases(args.runs)
    traffic_families(args.seeds)
    print(f"\n({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
