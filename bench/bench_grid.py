"""The planner's grid: speed against safety. The same traffic run with the planner sampled on
`intervals` = 100 (the default), 80 and 60 grid intervals (docs/planner.md "Grid"), paired:
every sampled point is run once per value, on the same draws and seed, so the runs of a point
differ only in the grid.

    python bench/bench_grid.py                     # the three families below, 2 workers
    python bench/bench_grid.py --points 10 --intervals 100 60

Families (each the base scenario of a bundled batch, with its draws):
  braking   scenarios/brake_approach_oncoming.yaml: the leader brakes at 2-12 s to 5-14 m/s at
            2-6 m/s^2, one oncoming car 600-1600 m ahead (Latin hypercube)
  oncoming  scenarios/oncoming_stream.yaml: Poisson oncoming streams of 100-600 veh/h whose
            drivers do not react to the ego (the worst case)
  adjacent  scenarios/dense_left_lane.yaml: one-way road, a lane-changing stream of faster cars
            in the left lane at 600-1800 veh/h

Per family and grid: outcomes, the referee's safety figures (collisions, smallest gap, time to
collision, return margin: docs/formats.md "Summary keys"), the planner's time per call, and the
paired comparison with the default grid (points whose outcome changed). The planner's ms are
measured in the same batch, the values of one point one after another, so their ratio to the
default's is read within one sitting.

A coarser grid is a change of results: the default stays at 100 intervals, the grid the
README's safety figures were measured with (docs/planner.md "Grid" says what the figures here
mean for a user who wants faster plans).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from cosim.batch.batch_file import load_batch  # noqa: E402
from cosim.batch.runner import run_batch  # noqa: E402
from ego.planner.config import PlannerConfig  # noqa: E402

DEFAULT_INTERVALS = PlannerConfig().grid.intervals       # 100

# name -> (base scenario, sampling, vary (without the grid), seed)
FAMILIES = {
    "braking": ("brake_approach_oncoming.yaml", "lhs", {
        "traffic.lead.speed_changes.0.at": {"uniform": [2, 12]},       # s
        "traffic.lead.speed_changes.0.speed": {"uniform": [5, 14]},    # m/s
        "traffic.lead.speed_changes.0.accel": {"uniform": [2, 6]},     # m/s^2
        "traffic.oncoming_car.x": {"uniform": [700, 1700]},            # m
    }, 17),
    "oncoming": ("oncoming_stream.yaml", "random", {
        "flows.oncoming.rate": {"choice": [100, 200, 300, 400, 500, 600]},   # veh/h
        "flows.oncoming.reacts_to_ego": {"choice": [False]},
    }, 7),
    "adjacent": ("dense_left_lane.yaml", "random", {
        "flows.adjacent.rate": {"choice": [600, 900, 1200, 1500, 1800]},     # veh/h
    }, 11),
}


def _batch_file(tmp: Path, family: str, points: int, intervals: list[int]) -> Path:
    """A batch file of the family over the bundled base scenario, paired by planner.intervals."""
    base, sampling, vary, seed = FAMILIES[family]
    batch = {"scenario": str(ROOT / "scenarios" / base), "runs": points, "seed": seed,
             "sampling": sampling, "vary": {**vary, "planner.intervals": {"choice": intervals}},
             "pair_by": ["planner.intervals"], "group_by": ["planner.intervals"],
             "name": f"grid_{family}"}
    path = tmp / f"grid_{family}.yaml"
    path.write_text(yaml.safe_dump(batch, sort_keys=False))
    return path


def _q(x, q: float) -> float:
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    return float(np.quantile(x, q)) if len(x) else float("nan")


def _num(x: float, width: int) -> str:
    """x to 2 decimals, or "-" (no such figure, e.g. no return margin on a one-way road)."""
    return f"{x:>{width}.2f}" if np.isfinite(x) else f"{'-':>{width}}"


def _rows(table, intervals: list[int]) -> list[dict]:
    col = "planner.intervals"
    table = table.assign(point=table["run"] // len(intervals))     # run = point x K + k
    ref = table[table[col] == DEFAULT_INTERVALS].set_index("point")
    out = []
    for n in intervals:
        t = table[table[col] == n]
        r = {"intervals": n, "runs": len(t),
             "overtake": float((t["outcome"] == "overtake").mean()),
             "collision": int((t["outcome"] == "collision").sum()),
             "errors": int((t["outcome"] == "error").sum()),
             "gap_min": float(t["min_gap_m"].min()), "gap_p05": _q(t["min_gap_m"], 0.05),
             "ttc_min": float(t["min_ttc_s"].min()), "ttc_p05": _q(t["min_ttc_s"], 0.05),
             "ret_min": float(t["min_return_margin_s"].min()),
             "ms_median": float(t["plan_ms_median"].median()),
             "ms_p99": float(t["plan_ms_p99"].max())}
        mine = t.set_index("point")
        both = mine.index.intersection(ref.index)
        r["changed"] = int((mine.loc[both, "outcome"] != ref.loc[both, "outcome"]).sum())
        ratios = (mine.loc[both, "plan_ms_median"] / ref.loc[both, "plan_ms_median"]).to_numpy(float)
        r["ms_ratio"] = float(np.nanmedian(ratios)) if np.isfinite(ratios).any() else float("nan")
        out.append(r)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--points", type=int, default=30, help="sampled points per family (default 30)")
    ap.add_argument("--intervals", type=int, nargs="+", default=[100, 80, 60])
    ap.add_argument("--families", nargs="+", default=list(FAMILIES), choices=list(FAMILIES))
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    if DEFAULT_INTERVALS not in a.intervals:
        a.intervals = [DEFAULT_INTERVALS, *a.intervals]
    t_all = time.perf_counter()
    print(f"Planner grid against the default ({DEFAULT_INTERVALS} intervals): {a.points} points per "
          f"family, each run once per grid on the same draws and seed; {a.workers} workers")
    print("ms = the planner's wall time per call (median over the runs of each run's median; p99: "
          "the largest run p99); ratio = median over the points of its run's median / the "
          "default's; changed = points whose outcome differs from the default's")
    hdr = (f"{'family':9} {'intervals':>9} {'runs':>4} {'overtake':>8} {'collis.':>7} {'errors':>6} "
           f"{'changed':>7} {'gap min':>7} {'gap p05':>7} {'TTC min':>7} {'TTC p05':>7} "
           f"{'return min':>10} {'ms median':>9} {'ratio':>5} {'ms p99':>6}")
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        for fam in a.families:
            path = _batch_file(tmp, fam, a.points, a.intervals)
            t0 = time.perf_counter()
            res = run_batch(load_batch(path), tmp / f"out_{fam}", workers=a.workers, progress=False)
            wall = time.perf_counter() - t0
            print(f"\n{fam}: {len(res.table)} runs in {wall:.0f} s")
            print(hdr)
            for r in _rows(res.table, a.intervals):
                print(f"{fam:9} {r['intervals']:>9} {r['runs']:>4} {r['overtake']:>8.2f} "
                      f"{r['collision']:>7} {r['errors']:>6} {r['changed']:>7} "
                      f"{r['gap_min']:>7.2f} {r['gap_p05']:>7.2f} {r['ttc_min']:>7.2f} "
                      f"{r['ttc_p05']:>7.2f} {_num(r['ret_min'], 10)} {r['ms_median']:>9.2f} "
                      f"{r['ms_ratio']:>5.2f} {r['ms_p99']:>6.1f}")
    print(f"\n({time.perf_counter() - t_all:.0f} s)")


if __name__ == "__main__":
    main()
