"""Run files and batch tables of the bundled scenarios, written once and compared later: proof
that a change of the code left every figure of the physics and the tables as it was.

    .venv/bin/python tools/same_results.py write DIR [--batch BATCH ...] [--workers N]
    .venv/bin/python tools/same_results.py compare BEFORE AFTER

`write` runs every bundled scenario (scenarios/*.yaml; batch_* and search_* files are not
scenarios) with both drivers into DIR/runs/<name>-<driver>/ (one `cosim run` each) and the
given batch files with `cosim batch --workers N` into DIR/batches/<name>/. `compare` checks
that trace.csv and traffic.csv are byte-identical, summary.json identical except wall_time_s
and plan_ms_*, plans.csv identical except solve_ms, and each batch's runs.csv identical except
the timing columns (docs/cosim.md "Determinism"). A summary key or a runs column that only
AFTER has (a metric added by the change) is listed, not counted as a difference: every value
BEFORE has must be as it was. Exit status 0 when everything matches, 1 otherwise.
"""
from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
COSIM = [sys.executable, "-m", "cosim"]
TIMING = ("wall_time_s", "plan_ms_median", "plan_ms_max", "plan_ms_p99")


def scenarios() -> list[Path]:
    """The bundled scenario files (not the batch and search files, which name a base scenario)."""
    return sorted(p for p in (ROOT / "scenarios").glob("*.yaml")
                  if not p.name.startswith(("batch_", "search_")))


def write(out: Path, batches: list[str], workers: int) -> None:
    for scn in scenarios():
        for driver in ("planner", "sumo"):
            d = out / "runs" / f"{scn.stem}-{driver}"
            subprocess.run(COSIM + ["run", str(scn), "--out", str(d), "--driver", driver,
                                    "--force"], cwd=ROOT, check=True, stdout=subprocess.DEVNULL)
    for b in batches:
        d = out / "batches" / Path(b).stem
        subprocess.run(COSIM + ["batch", b, "--out", str(d), "--workers", str(workers),
                                "--force"], cwd=ROOT, check=True, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL)


def _header(path: Path) -> list[str]:
    with open(path, newline="") as f:
        return next(csv.reader(f))


def _csv_rows(path: Path, drop: tuple[str, ...], columns: list[str] | None = None) -> list[list[str]]:
    """The rows of a CSV file without the columns `drop` and plan_ms*, and, given `columns`,
    only those columns."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    keep = [i for i, c in enumerate(rows[0]) if c not in drop and not c.startswith("plan_ms")
            and (columns is None or c in columns)]
    return [[r[i] for i in keep] for r in rows]


def _summary(path: Path, keys: dict | None = None) -> dict:
    """summary.json without the timing keys, and, given `keys`, only those keys."""
    s = json.loads(path.read_text())
    return {k: v for k, v in s.items() if k not in TIMING and (keys is None or k in keys)}


def _added(before: list | dict, after: list | dict, where: str, added: dict[str, str]) -> None:
    for k in after:
        if k not in before:
            added.setdefault(k, where)


def compare(before: Path, after: Path) -> list[str]:
    bad: list[str] = []
    added: dict[str, str] = {}       # keys or columns only AFTER has, and where first seen
    runs = sorted(p.name for p in (before / "runs").iterdir()) if (before / "runs").exists() else []
    for name in runs:
        a, b = before / "runs" / name, after / "runs" / name
        for f in ("trace.csv", "traffic.csv"):
            if (a / f).read_bytes() != (b / f).read_bytes():
                bad.append(f"{name}/{f}: bytes differ")
        if _csv_rows(a / "plans.csv", ("solve_ms",)) != _csv_rows(b / "plans.csv", ("solve_ms",)):
            bad.append(f"{name}/plans.csv: differs (solve_ms aside)")
        sa = _summary(a / "summary.json")
        _added(sa, _summary(b / "summary.json"), f"{name}/summary.json", added)
        if sa != _summary(b / "summary.json", sa):
            bad.append(f"{name}/summary.json: differs (timing aside)")
    batches = sorted(p.name for p in (before / "batches").iterdir()) if (before / "batches").exists() else []
    for name in batches:
        a, b = before / "batches" / name / "runs.csv", after / "batches" / name / "runs.csv"
        if not b.is_file():
            print(f"batch {name}: not in {after}, not compared")
            continue
        ha = _header(a)
        _added(ha, _header(b), f"batch {name}/runs.csv", added)
        if _csv_rows(a, ("wall_time_s",)) != _csv_rows(b, ("wall_time_s",), ha):
            bad.append(f"batch {name}/runs.csv: differs (timing columns aside)")
    for k, where in added.items():
        print(f"new in {after}: {k} (first in {where}), not compared")
    print(f"compared {len(runs)} runs and the batches present in both: "
          f"{'identical' if not bad else f'{len(bad)} differences'}")
    return bad


def main() -> int:
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="cmd", required=True)
    w = sub.add_parser("write")
    w.add_argument("out", type=Path)
    w.add_argument("--batch", action="append", default=[])
    w.add_argument("--workers", type=int, default=2)
    c = sub.add_parser("compare")
    c.add_argument("before", type=Path)
    c.add_argument("after", type=Path)
    a = ap.parse_args()
    if a.cmd == "write":
        write(a.out.resolve(), a.batch, a.workers)
        return 0
    bad = compare(a.before, a.after)
    for line in bad:
        print(line)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
