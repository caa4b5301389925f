"""Planner scaling benchmark: (a) time per replan against the horizon sampling N on the seed
case, with a least-squares fit (slope in ms per node, exponent of a log-log fit: the QP is
banded, so the cost should grow about linearly); (b) the same QPs through every installed
qpsolvers back-end, side by side (solve time, objective, relative objective difference to the
best), with the planner's own cached OSQP solve as the baseline of the ratios.

    .venv/bin/python bench/bench_scaling.py [--quick] [--runs 3]

Prints its figures (it does not write bench/RESULTS.md: bench/run_all.py does).
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import time
import warnings

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests", "ego", "planner"))

import planner_cases as C  # noqa: E402
from last_qp import LastQP  # noqa: E402

from ego.planner import OvertakePlanner, PlannerConfig  # noqa: E402
from ego.planner.qp import LethargyQP, objective  # noqa: E402
from ego.planner.solvers import OsqpBackend  # noqa: E402

# grid intervals (N = intervals + 1 nodes; the first fine_intervals cover the next fine_time s
# of nominal travel, ego/planner/grid.py)
BASE = PlannerConfig().grid.intervals      # the default configuration: baseline of the ratios in (a)
GRID = sorted({60, 80, BASE, 120, 160, 240, 320, 480})
GRID_QUICK = sorted({60, BASE, 160, 320})

QP_CASES = {
    # name: (layout, cars, config overrides)
    "seed (1 leader)": ("two_way", [C.leader()], C.REPORT_ASSUMPTION),
    "oncoming 1000 m (ego first)": ("two_way", [C.leader(), C.oncoming(1000.0)], {}),
    "oncoming 300 m (O first)": ("two_way", [C.leader(), C.oncoming(300.0)], {}),
    "adjacent (one_way)": ("one_way", [C.leader(), C.adjacent(100.0, 22.0)], {}),
}


REC = LastQP()


def replan_times(intervals: int, runs: int, n_replans: int):
    """Replan every 2 s on the seed case with the ego exactly on the plan; returns (N, plan()
    times in ms of the warm replans, iterations, (cold OSQP solve ms, its iterations) of the
    last QP)."""
    ms, its, cfg = [], [], None
    for _ in range(runs):
        cfg = PlannerConfig.from_flat(intervals=intervals, **C.REPORT_ASSUMPTION)
        pl = OvertakePlanner(cfg, C.road(), C.EGO_LENGTH, C.EGO_WIDTH, C.SET_SPEED)
        cars = [C.leader()]
        ego, prev = C.seed_ego(), None
        for k in range(n_replans + 1):
            t = 2.0 * k
            if prev is not None:
                ego = C.ego_on(prev, t)
            r = pl.plan(t, ego, C.snapshot(t, C.propagate(cars, t)), prev)
            if r.status == "solved" and k > 0:     # the cold first call (setup) is left out
                ms.append(r.solve_ms)
                its.append(r.iterations)
            if r.accepted:
                prev = r.trajectory
    return intervals + 1, ms, its, cold_solve(cfg, 4 * runs + 3)


def cold_solve(cfg, reps):
    """The planner's last QP solved from zero by a set-up OSQP object (no warm start, no
    polishing): the linear algebra of one solve, min ms over reps (least noisy on a shared
    machine) and iterations."""
    key, d, zbar = REC.last
    qp = LethargyQP(key)
    Px, q, Ax, l, u = qp.assemble(d, zbar, cfg)
    be = OsqpBackend(PlannerConfig.from_flat(fallback_solver=None, osqp_max_iter=20000, osqp_polish=False))
    be.solve(qp, Px, q, Ax, l, u)
    prob = be.problem(qp.key)
    ts = []
    for _ in range(reps):
        prob.warm_start(x=np.zeros(qp.n), y=np.zeros(qp.m))
        t0 = time.perf_counter()
        r = prob.solve(raise_error=False)
        ts.append((time.perf_counter() - t0) * 1e3)
    return float(np.min(ts)), int(r.info.iter)


def fit(N, t):
    """Least squares t = a + b N, and log t = log c + e log N."""
    N, t = np.asarray(N, float), np.asarray(t, float)
    b, a = np.polyfit(N, t, 1)
    e, lc = np.polyfit(np.log(N), np.log(t), 1)
    pred = a + b * N
    r2 = 1.0 - np.sum((t - pred) ** 2) / max(np.sum((t - t.mean()) ** 2), 1e-12)
    return a, b, e, np.exp(lc), r2


def section_a(grid, runs, n_replans):
    print("### (a) Time per replan against the horizon sampling N (seed case)\n")
    print(f"{runs} run(s) x {n_replans} replans every 2 s with the ego on the plan; the cold "
          "first call is left out. plan() = the whole warm replan (situation, orders, QP "
          "assembly, OSQP, exact check, extraction, verification), in ms: median, p95 and min (the machine "
          "is shared: the min is the least noisy). Cold solve = the last QP solved from zero by "
          "OSQP (set-up excluded, no polishing), min ms of repeats, its iterations and ms per "
          "iteration.\n")
    print("| intervals | N | replans | plan() median | p95 | min | iterations (median) "
          "| median / baseline | cold solve ms | cold iterations | ms / iteration |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    rows = {}
    for n in grid:
        rows[n] = replan_times(n, runs, n_replans)
    base = np.median(rows[BASE][1]) if BASE in rows else None
    for n, (N, ms, its, (cms, cit)) in rows.items():
        ratio = f"{np.median(ms) / base:.2f}" if base else "-"
        tag = " (baseline: default)" if n == BASE else ""
        print(f"| {n} | {N} | {len(ms)} | {np.median(ms):.2f} | "
              f"{np.percentile(ms, 95):.2f} | {np.min(ms):.2f} | {np.median(its):.0f} | "
              f"{ratio}{tag} | {cms:.2f} | {cit} | {cms / max(cit, 1):.4f} |")
    Ns = [v[0] for v in rows.values()]
    print()
    for label, y in (("median replan", [np.median(v[1]) for v in rows.values()]),
                     ("min replan", [np.min(v[1]) for v in rows.values()]),
                     ("cold solve per OSQP iteration", [v[3][0] / max(v[3][1], 1)
                                                        for v in rows.values()])):
        a, b, e, c, r2 = fit(Ns, y)
        print(f"* {label}: least squares t = {a:.3g} ms + {b * 1e3:.3g} us x N (R^2 {r2:.3f}); "
              f"log-log fit t ~ {c:.3g} x N^{e:.2f}.")
    print(f"\nN from {min(Ns)} to {max(Ns)}. The warm replan needs about the same number of "
          "iterations at every N, so its time is a fixed part (Python: situation, orders, "
          "assembly, verification) plus a part linear in N; the exponent of the "
          "per-iteration cost is the one to read for the banded KKT solve (1 = linear).\n")


def final_qps(cases):
    """The last QP the planner solved for each case (after its relinearisation)."""
    out = {}
    for name, (layout, cars, ov) in cases.items():
        cfg = PlannerConfig.from_flat(**ov)
        pl = OvertakePlanner(cfg, C.road(layout), C.EGO_LENGTH, C.EGO_WIDTH, C.SET_SPEED)
        REC.last = None
        r = pl.plan(0.0, C.seed_ego(), C.snapshot(0.0, cars), None)
        if not r.accepted or REC.last is None:
            print(f"  ({name}: no plan: {r.reason[:80]})")
            continue
        key, d, zbar = REC.last
        qp = LethargyQP(key)
        out[name] = (cfg, qp, qp.assemble(d, zbar, cfg), r.order)
    return out


def _solve_worker(conn, name, prob, runs):
    """Child process: solve `prob` runs times with qpsolvers back-end `name`."""
    import qpsolvers

    ts, x, found = [], None, False
    opts = {"backend": "sparse"} if name == "proxqp" else {}
    for _ in range(runs):
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sol = qpsolvers.solve_problem(prob, solver=name, **opts)
        ts.append((time.perf_counter() - t0) * 1e3)
        found = bool(sol.found) and sol.x is not None and bool(np.all(np.isfinite(sol.x)))
        x = sol.x
    conn.send((found, ts, x))


def _timed(name, prob, runs, timeout):
    """(found, times ms, x) or None after timeout s (the back-end runs in a child process, so a
    back-end that stalls on this QP is stopped and reported, not waited for)."""
    import multiprocessing as mp

    ctx = mp.get_context("fork")
    a, b = ctx.Pipe(duplex=False)
    pr = ctx.Process(target=_solve_worker, args=(b, name, prob, runs), daemon=True)
    pr.start()
    out = a.recv() if a.poll(timeout) else None
    if out is None:
        pr.kill()
    pr.join()
    return out


def _problem(qp, Px, q, Ax, l, u):
    """The planner's OSQP-form QP as a qpsolvers Problem (the planner's own conversion)."""
    from ego.planner.solvers import to_qpsolvers_problem

    return to_qpsolvers_problem(qp, Px, q, Ax, l, u)


def section_b(runs, timeout):
    import qpsolvers

    solvers = list(qpsolvers.available_solvers)
    print("### (b) The same QPs through every installed qpsolvers back-end\n")
    print(f"Back-ends: {', '.join(solvers)} (qpsolvers {qpsolvers.__version__}, default "
          "settings of each; proxqp with its sparse back-end), plus the planner's own OSQP "
          "path (`planner osqp`: osqp API, set up once, the planner's tolerances, solved cold each time), "
          f"the baseline of the ratios. Time: median of {runs} solves in ms, qpsolvers' "
          f"conversion included; a back-end still running after {timeout:.0f} s is stopped "
          "(`timeout`). rel. obj = (obj - best)/|best| over the back-ends that solved; the "
          "objective is 1/2 x'Px + q'x without the constant part of the cost.\n")
    print("| QP | order | n vars | m rows | back-end | status | time ms | x baseline | "
          "objective | rel. obj vs best |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, (_cfg, qp, (Px, q, Ax, l, u), order) in final_qps(QP_CASES).items():
        prob, P = _problem(qp, Px, q, Ax, l, u)
        res = {}
        be = OsqpBackend(PlannerConfig.from_flat(fallback_solver=None))
        be.solve(qp, Px, q, Ax, l, u)   # set-up (and first solve) not timed
        ts = []
        for _ in range(runs):
            osq = be.problem(qp.key)
            osq.warm_start(x=np.zeros(qp.n), y=np.zeros(qp.m))
            t0 = time.perf_counter()
            r = osq.solve(raise_error=False)
            ts.append((time.perf_counter() - t0) * 1e3)
        ok = r.info.status_val == 1
        res["planner osqp"] = ("solved" if ok else str(r.info.status), np.median(ts),
                               objective(P, q, np.asarray(r.x)) if ok else np.nan)
        for s in solvers:
            out = _timed(s, prob, runs, timeout)
            if out is None:
                res[s] = ("timeout", np.nan, np.nan)
                continue
            found, ts, x = out
            res[s] = ("solved" if found else "failed", np.median(ts),
                      objective(P, q, np.asarray(x)) if found else np.nan)
        objs = [v[2] for v in res.values() if np.isfinite(v[2])]
        best = min(objs) if objs else np.nan
        base = res["planner osqp"][1]
        for s, (st, tm, ob) in res.items():
            rel = (ob - best) / max(abs(best), 1e-12) if np.isfinite(ob) else np.nan
            tms = f"{tm:.2f}" if np.isfinite(tm) else f"> {timeout * 1e3:.0f}"
            rat = f"{tm / base:.2f}" if np.isfinite(tm) else "-"
            print(f"| {name} | {order} | {qp.n} | {qp.m} | {s} | {st} | {tms} | {rat} | "
                  f"{ob:.6g} | {rel:.2e} |", flush=True)
    print()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer N and runs (< 1 min)")
    ap.add_argument("--runs", type=int, default=None)
    args = ap.parse_args(argv)
    runs = args.runs or (1 if args.quick else 3)
    t0 = time.perf_counter()
    print(f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"Python {platform.python_version()}.\n")
    section_a(GRID_QUICK if args.quick else GRID, runs, 5 if args.quick else 8)
    section_b(3 if args.quick else 2 * runs + 1, 4.0 if args.quick else 10.0)
    print(f"(bench_scaling took {time.perf_counter() - t0:.1f} s)")


if __name__ == "__main__":
    main()
