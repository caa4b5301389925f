"""An independent check of the planner's competence in oncoming streams: pure kinematics on the
recorded trajectories of each run, none of the planner's code.

For every run of scenarios/oncoming_stream.yaml at a rate (veh/h) and seed, with the planner
and with SUMO's own driver, the check looks for *pull-out windows* in the run's own
trace.csv and traffic.csv: a moment t0, every 0.5 s until the first overtake, with the ego
wholly in its lane behind the leader, such that a pass started then fits:
- the ego accelerates from its recorded speed at ax_max (1 m/s^2) up to v_max (set speed +
  2.78 m/s, below the road's limit), and counts as in the left lane from t0;
- it is past the leader once it is the return gap (the planner's own: time gap and RSS
  distance) ahead of it, and out of the left lane lane_change_time / 2 later;
- at most max_time_in_left in the left lane; no oncoming car met before that;
- the *slack* of the window is how many metres the nearest oncoming car ahead is beyond the
  distance the planner's margins ask at that moment (bumper contact + m_lon + tau_onc times
  the closing speed).
A run has a usable window if some t0 gives a slack of at least SLACK metres. The figure is the
share of such runs in which the driver did overtake.

    .venv/bin/python bench/gap_check.py [--rates 100 200 ...] [--seeds N] [--slack 20]
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from cosim.runner import run_scenario  # noqa: E402
from cosim.scenario import parse_scenario  # noqa: E402
from ego.planner import PlannerConfig  # noqa: E402
from ego.planner.corridor import return_gap  # noqa: E402 - the planner's own return rule

EGO_LEN = 4.63   # m, Volvo S60


def scenario(rate: float, seed: int, driver: str) -> dict:
    d = yaml.safe_load((ROOT / "scenarios" / "oncoming_stream.yaml").read_text())
    d["flows"][0]["rate"] = rate
    d["simulation"]["seed"] = seed
    d["ego"]["driver"] = driver
    return d


def windows(trace: pd.DataFrame, traffic: pd.DataFrame, set_speed: float, speed_limit: float,
            cfg: PlannerConfig, first_overtake_t: float | None) -> list[tuple[float, float]]:
    """(t0, slack m) of every pull-out moment checked."""
    lead = traffic[traffic["id"] == "lead"].set_index("t")
    onc = traffic[traffic["lane"] == "left"]
    by_car = {vid: g.sort_values("t") for vid, g in onc.groupby("id")}
    v_top = min(set_speed + 2.78, speed_limit - cfg.limits.speed_limit_margin)
    a = cfg.limits.ax_max
    out = []
    t_end = trace["t"].iloc[-1]
    for row in trace.iloc[::10].itertuples():            # every 0.5 s
        t0 = row.t
        if first_overtake_t is not None and t0 >= first_overtake_t:
            break
        if t0 not in lead.index or row.y + 0.5 * 1.87 > 0.0:
            continue
        xL, vL = float(lead.at[t0, "x"]), float(lead.at[t0, "speed"])
        if row.x >= xL:
            continue
        tau = np.arange(0.0, cfg.limits.max_time_in_left + 0.05, 0.05)
        t_acc = max(0.0, (v_top - row.vx) / a)
        ve = np.where(tau < t_acc, row.vx + a * tau, max(v_top, row.vx))
        xe = row.x + np.where(tau < t_acc, row.vx * tau + 0.5 * a * tau ** 2,
                              row.vx * t_acc + 0.5 * a * t_acc ** 2 + ve * (tau - t_acc))
        xl = xL + vL * tau
        half = 0.5 * (EGO_LEN + 4.6)
        past = np.flatnonzero(xe - xl - half >= [return_gap(vL, v, cfg) for v in ve])
        if len(past) == 0:
            continue
        k_exit = past[0] + int(round(0.5 * cfg.margins.lane_change_time / 0.05))
        if k_exit >= len(tau) or t0 + tau[k_exit] > t_end:
            continue
        t_exit = t0 + tau[k_exit]
        slack = np.inf
        for g in by_car.values():
            ts, xs, vs = g["t"].to_numpy(), g["x"].to_numpy(), g["speed"].to_numpy()
            if ts[-1] < t0 or ts[0] > t_exit:
                continue
            sel = (ts >= t0) & (ts <= t_exit)
            if sel.any():
                gap = xs[sel] - np.interp(ts[sel], t0 + tau, xe) - half
                if gap[0] <= 0.0:             # already behind the ego: never met
                    continue
                if gap.min() <= 0.0:          # met while the ego is in the left lane
                    slack = -np.inf
                    break
            if ts[0] <= t_exit <= ts[-1]:
                xj, vj = np.interp(t_exit, ts, xs), np.interp(t_exit, ts, vs)
                gap = xj - xe[k_exit] - half
                if gap > 0:
                    slack = min(slack, gap - cfg.margins.m_lon - cfg.margins.tau_onc * (ve[k_exit] + vj))
        out.append((t0, slack))
    return out


def one(rate: float, seed: int, driver: str, cfg: PlannerConfig) -> dict:
    data = scenario(rate, seed, driver)
    scn = parse_scenario(data, f"gap_check[{rate}, {seed}, {driver}]")
    with tempfile.TemporaryDirectory() as tmp:
        summ = run_scenario(scn, Path(tmp))
        trace = pd.read_csv(Path(tmp) / "trace.csv")
        traffic = pd.read_csv(Path(tmp) / "traffic.csv")
    ws = windows(trace, traffic, scn.ego.set_speed, scn.road.speed_limit, cfg,
                 summ.get("first_overtake_t_s"))
    best = max((s for _, s in ws), default=-np.inf)
    return {"rate": rate, "seed": seed, "driver": driver, "outcome": summ["outcome"],
            "best_slack_m": best, "collision": summ["collisions"] > 0 or summ["sumo_collisions"] > 0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rates", type=float, nargs="+", default=[100, 200, 300, 400, 500, 600])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--slack", type=float, default=20.0, help="m, a usable window's least slack")
    args = ap.parse_args()
    cfg = PlannerConfig()
    t_start = time.perf_counter()
    rows = [one(r, s, d, cfg) for r in args.rates for s in range(1, args.seeds + 1)
            for d in ("planner", "sumo")]
    df = pd.DataFrame(rows)
    print(f"oncoming stream (scenarios/oncoming_stream.yaml: leader 15 m/s, set speed 22 m/s, "
          f"90 s), {args.seeds} seeds per rate;")
    print(f"usable window: a pull-out moment with >= {args.slack:g} m of slack (kinematics on "
          f"the run's recorded trajectories)")
    print(f"{'rate':>5} {'driver':>8} {'runs':>5} {'with window':>12} {'overtook':>9} "
          f"{'share':>6} {'collisions':>10}")
    for (rate, driver), g in df.groupby(["rate", "driver"]):
        w = g[g["best_slack_m"] >= args.slack]
        ok = int((w["outcome"] == "overtake").sum())
        share = f"{ok / len(w):.2f}" if len(w) else "-"
        print(f"{rate:5.0f} {driver:>8} {len(g):5d} {len(w):12d} {ok:9d} {share:>6} "
              f"{int(g['collision'].sum()):10d}")
    pl = df[(df["driver"] == "planner") & (df["best_slack_m"] >= args.slack)]
    total = (pl["outcome"] == "overtake").mean() if len(pl) else float("nan")
    print(f"planner, all rates: overtook in {total:.2f} of the {len(pl)} runs with a usable "
          f"window (target >= 0.90)")
    print(f"({time.perf_counter() - t_start:.0f} s)")


if __name__ == "__main__":
    main()
