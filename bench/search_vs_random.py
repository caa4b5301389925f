"""The search against random sampling on the same budget (issue 15, README "Finding the
failures"): for each seed, `cosim search scenarios/search_braking_leader.yaml` (TPE) and a batch
of the same family, the same number of runs, with `sampling: random` and the same seed; the
worst run each found (lowest min TTC, a collision below any) and which is worse.

    .venv/bin/python bench/search_vs_random.py [--seeds 1 2 3 4 5] [--runs 60] [--workers 2]
                                               [--sampler tpe] [--out runs/search_vs_random]
                                               [--reuse]

Prints a Markdown table (the README's) and writes it to OUT/table.md; `--reuse` reads the
directories of an earlier call instead of running again. Besides the worst run of each: the run
at which the search found it (its first `startup_trials` runs are random), and how many runs of
each came below CLOSE s.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
FAMILY = ROOT / "scenarios" / "search_braking_leader.yaml"
CLOSE = 1.3             # s: a min TTC below this is a close call


def worst(table) -> tuple[float, int]:
    """(lowest min TTC, collisions) of a runs or trials table."""
    ok = table[table["outcome"] != "error"]
    return float(ok["min_ttc_s"].min()), int((ok["outcome"] == "collision").sum())


def files(out: Path, seed: int, runs: int, sampler: str) -> tuple[Path, Path]:
    """The search file and the random batch file of one seed, in `out`."""
    spec = yaml.safe_load(FAMILY.read_text())
    spec.update(runs=runs, seed=seed, sampler=sampler, scenario=str(FAMILY.parent / spec["scenario"]))
    search = out / f"search_{seed}.yaml"
    search.write_text(yaml.safe_dump(spec, sort_keys=False))
    batch = {k: v for k, v in spec.items() if k not in ("objective", "sampler")}
    rnd = out / f"random_{seed}.yaml"
    rnd.write_text(yaml.safe_dump({**batch, "sampling": "random"}, sort_keys=False))
    return search, rnd


def fmt(ttc: float, collisions: int) -> str:
    return ("collision" if collisions else f"{ttc:.3f}") + (f" ({collisions} runs)" if collisions else "")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    ap.add_argument("--runs", type=int, default=60)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--sampler", default="tpe", choices=["tpe", "cmaes"])
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "search_vs_random")
    ap.add_argument("--reuse", action="store_true", help="read the directories of an earlier call")
    a = ap.parse_args()
    import pandas as pd

    from cosim.batch.runner import run_batch
    from cosim.search.runner import run_search

    a.out.mkdir(parents=True, exist_ok=True)
    lines = [f"| seed | random: lowest min TTC (s) | {a.sampler} search: lowest min TTC (s) | "
             f"search worse | search's worst found at run | runs below {CLOSE} s, random / search | "
             f"time (s), random / search |", "|---|---|---|---|---|---|---|"]
    wins = 0
    for seed in a.seeds:
        search, rnd = files(a.out, seed, a.runs, a.sampler)
        t0 = time.monotonic()
        if a.reuse:
            r_table = pd.read_parquet(a.out / f"random_{seed}" / "runs.parquet")
            s_table = pd.read_parquet(a.out / f"search_{seed}" / "trials.parquet")
        else:
            r_table = run_batch(rnd, a.out / f"random_{seed}", workers=a.workers, force=True, progress=False).table
        t1 = time.monotonic()
        if not a.reuse:
            s_table = run_search(search, a.out / f"search_{seed}", workers=a.workers, force=True,
                                 progress=False).table
        t2 = time.monotonic()
        (rt, rc), (st, sc) = worst(r_table), worst(s_table)
        better = (sc > 0 and rc == 0) or (sc == rc == 0 and st < rt) or (sc > 0 and rc > 0 and st < rt)
        wins += better
        at = int(s_table.loc[s_table["min_ttc_s"].idxmin(), "run"])
        close = f"{int((r_table['min_ttc_s'] < CLOSE).sum())} / {int((s_table['min_ttc_s'] < CLOSE).sum())}"
        times = "–" if a.reuse else f"{t1 - t0:.0f} / {t2 - t1:.0f}"
        lines.append(f"| {seed} | {fmt(rt, rc)} | {fmt(st, sc)} | {'yes' if better else 'no'} | {at} | "
                     f"{close} | {times} |")
        print(lines[-1], file=sys.stderr, flush=True)      # progress; the table at the end
    lines.append(f"\nThe search's worst case is worse in {wins} of {len(a.seeds)} seeds "
                 f"({a.runs} runs each, {a.workers} workers).")
    text = "\n".join(lines) + "\n"
    (a.out / "table.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
