"""Long runs: memory and per-step cost stay flat.

1. Peak memory of one run against its length: the same traffic for 4 and for 40 simulated
   minutes, each in a fresh process (its VmHWM), with the run files written (`cosim run`) and
   without (a batch run). Target: 40 min at most 30 MB above 4 min.
2. Peak memory of a day: the same road with a convoy crawling at 1 m/s (so that 24 h fit on
   it) for 1 h and for 24 h, each in a fresh process with its run files written. Target: the
   24 h run fits in the memory of the 1 h run.
3. One long simulated run (default 1 h) with a slow leader and an oncoming flow, planner on:
   resident memory and wall time per step in windows of simulated time. The ratio of the last
   window's per-step cost to the first one's should stay near 1.
4. Many consecutive runs in one process (default 1000 short runs): resident memory after each
   hundred runs.

    .venv/bin/python bench/bench_soak.py [--short-min 4] [--long-min 40] [--day-hours 24]
                                         [--hours 1] [--runs 1000]
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from cosim.runner import Run, run_scenario  # noqa: E402
from cosim.scenario import parse_scenario  # noqa: E402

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


def crawl_scenario(duration: float):
    """A day-long run on the same road: a convoy crawling at 1 m/s (the ego, set speed 1.2 m/s,
    behind a 1 m/s leader: every planner call is made and recorded, none can overtake) while
    the oncoming stream goes by at its usual speed; 24 h take 86 km."""
    return parse_scenario({
        "name": "soak-crawl",
        "road": {"layout": "two_way", "length": 100_000.0, "lane_width": 3.5, "speed_limit": 25.0},
        "simulation": {"duration": duration, "step": 0.05, "seed": 1},
        "ego": {"x": 100.0, "speed": 1.0, "set_speed": 1.2},
        "traffic": [{"id": "lead", "lane": "ego", "x": 120.0, "speed": 1.0}],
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


def peak_mb() -> float:
    """This process's peak resident memory (VmHWM of its own address space)."""
    with open("/proc/self/status") as f:
        return int(next(ln for ln in f if ln.startswith("VmHWM:")).split()[1]) / 1024


def one_run(minutes: float, files: bool, crawl: bool = False) -> None:
    """(in a fresh process) run the long (or the crawl) scenario for `minutes`; print the
    simulated time reached and the peak memory."""
    make = crawl_scenario if crawl else long_scenario
    with tempfile.TemporaryDirectory() as out:
        summary = run_scenario(make(minutes * 60.0), Path(out) if files else None)
        print(f"{summary['sim_time_s']} {peak_mb():.1f}")


def peaks(short: float, long: float) -> None:
    print(f"peak memory of one run in a fresh process (VmHWM, MB), the same traffic for "
          f"{short:g} and {long:g} simulated minutes")
    print(f"{'':32} {f'{short:g} min':>8} {f'{long:g} min':>8} {'difference':>11}")
    for files, label in ((True, "run files written (cosim run)"), (False, "no run files (a batch run)")):
        mb = []
        for minutes in (short, long):
            out = subprocess.run([sys.executable, __file__, "--one-run", str(minutes)]
                                 + (["--files"] if files else []),
                                 capture_output=True, text=True, check=True).stdout
            mb.append(float(out.split()[-1]))
        print(f"{label:32} {mb[0]:>8.1f} {mb[1]:>8.1f} {mb[1] - mb[0]:>+10.1f}   (target <= +30)")


def day(hours: float) -> None:
    print(f"peak memory of one run in a fresh process (VmHWM, MB) with its run files written: "
          f"a convoy crawling at 1 m/s beside an oncoming stream, 1 h and {hours:g} h simulated")
    mb, reached = [], []
    for h in (1.0, hours):
        out = subprocess.run([sys.executable, __file__, "--one-run", str(h * 60.0), "--files",
                              "--crawl"], capture_output=True, text=True, check=True).stdout
        t, m = out.split()[-2:]
        reached.append(float(t) / 3600.0)
        mb.append(float(m))
    print(f"{'1 h':>8} {f'{hours:g} h':>8} {'difference':>11}   (simulated: {reached[0]:.2f} h and "
          f"{reached[1]:.2f} h)")
    print(f"{mb[0]:>8.1f} {mb[1]:>8.1f} {mb[1] - mb[0]:>+10.1f}   (target: the {hours:g} h run fits "
          f"in the memory of the 1 h run)")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--short-min", type=float, default=4.0, help="simulated minutes, short run")
    ap.add_argument("--long-min", type=float, default=40.0, help="simulated minutes, long run")
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--window-s", type=float, default=600.0, help="simulated seconds per window")
    ap.add_argument("--one-run", type=float, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--files", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--crawl", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--day-hours", type=float, default=24.0, help="simulated hours of the crawl run")
    a = ap.parse_args()
    if a.one_run is not None:
        one_run(a.one_run, a.files, a.crawl)
        return

    peaks(a.short_min, a.long_min)
    print()
    day(a.day_hours)
    print()

    s = long_scenario(a.hours * 3600.0)
    per_window = int(round(a.window_s / s.simulation.step))
    marks = []

    import libsumo

    def on_step(k: int) -> None:
        if (k + 1) % per_window == 0:
            marks.append((k + 1, time.perf_counter(), rss_mb(), libsumo.vehicle.getIDCount()))

    t0, m0 = time.perf_counter(), rss_mb()
    summary, _, plans = Run(s, on_step=on_step, keep_plan_trajectories=False).execute()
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
