"""The planner's time per replan on the seed case against another revision, in one sitting.

    .venv/bin/python bench/bench_against.py REV [--pairs 3]

Checks REV out into a temporary git worktree, then runs this revision's `bench_planner.py`
there and here, alternately, `--pairs` times. The script puts its own repository first on
sys.path, so the copy in the worktree times REV's planner with today's measurement. Prints the
seed case's plan() median and "best" (bench_planner.py part A) of each run and the ratios
here / REV: the figure of issue 12's planner target (README "Speed", against b9c9779).
"""
from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CASE = "seed (1 leader)"


def seed_row(bench: Path) -> tuple[float, float]:
    """(plan() median, best) in ms of the seed case, from one run of `bench` (bench_planner.py)."""
    out = subprocess.run([sys.executable, str(bench)], capture_output=True, text=True, check=True,
                         cwd=bench.parent.parent).stdout
    for line in out.splitlines():
        if line.startswith(CASE):
            # calls, median, "/", p95, situation, orders, solve, verify, iters, bare, plan/bare,
            # first, best, bare, plan/bare
            cols = line[len(CASE):].split()
            if len(cols) != 15:
                raise SystemExit(f"unexpected bench_planner.py row: {line!r}")
            return float(cols[1]), float(cols[12])
    raise SystemExit(f"no {CASE!r} row in bench_planner.py's output")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rev", help="the revision to compare with (e.g. b9c9779)")
    ap.add_argument("--pairs", type=int, default=3)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench_against_") as tmp:
        wt = Path(tmp) / "rev"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(wt), a.rev],
                       check=True, capture_output=True)
        try:
            theirs = wt / "bench" / "bench_planner_now.py"
            shutil.copy(ROOT / "bench" / "bench_planner.py", theirs)
            ours = ROOT / "bench" / "bench_planner.py"
            print(f"seed case, ms per replan: plan() median and best, {a.pairs} interleaved pairs")
            print(f"{'pair':>4} {a.rev + ' median':>16} {'best':>6} {'here median':>12} {'best':>6} "
                  f"{'ratio median':>13} {'ratio best':>11}")
            med, best = [], []
            for k in range(a.pairs):
                r_med, r_best = seed_row(theirs)
                h_med, h_best = seed_row(ours)
                med.append(h_med / r_med)
                best.append(h_best / r_best)
                print(f"{k + 1:>4} {r_med:>16.2f} {r_best:>6.2f} {h_med:>12.2f} {h_best:>6.2f} "
                      f"{med[-1]:>13.2f} {best[-1]:>11.2f}")
            print(f"here / {a.rev}: median {min(med):.2f}-{max(med):.2f} "
                  f"(median of pairs {statistics.median(med):.2f}), best {min(best):.2f}-"
                  f"{max(best):.2f} (median of pairs {statistics.median(best):.2f})   (target <= 0.60)")
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(wt)],
                           check=False, capture_output=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
