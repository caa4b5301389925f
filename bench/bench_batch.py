"""Batch throughput: runs per minute of a family (default the seed family and the oncoming-flow
comparison) with 1 and 2 local workers and a 2-worker Dask LocalCluster, the scaling ratios and
the engine's overhead per run.

    python bench/bench_batch.py                 # 60 runs of each default batch
    python bench/bench_batch.py --runs 50 --configs local1,local2 --batch scenarios/batch_seed_family.yaml
    python bench/bench_batch.py --write         # also replace the "## Batch" section of bench/RESULTS.md

Engine overhead per run = wall x workers / runs - mean run wall time: what the batch adds to
each run beyond the run's own `wall_time_s` (worker start-up, planning and writing the scenario
files, shipping the task and the result, journal and tables, idle workers at the end),
target <= 50 ms. It is split into the steady overhead per run (from the arrival times of the
results: what a run costs beyond its own wall time once the workers are going), the start
(until the first result, less one run) and the end (after the last result).

Each configuration runs in a fresh interpreter. Wall time is measured around the whole batch
(worker start-up, planning and writing the scenario files, journal and tables included); a Dask
cluster is started before its clock starts.
The tables of every configuration are checked to be identical (wall and planner times aside).
"""
from __future__ import annotations

import argparse
import os
import platform
import re
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from cosim.batch.batch_file import load_batch  # noqa: E402
from cosim.batch.rows import RowBook  # noqa: E402
from cosim.batch.runner import run_batch  # noqa: E402
from cosim.batch.tables import TIMING_COLUMNS  # noqa: E402


def source_hash() -> str:
    """A hash of the project's code: a run's results change when it changes."""
    import hashlib
    h = hashlib.sha256()
    for pkg in ("cosim", "ego", "sumo_net"):
        for f in sorted((ROOT / pkg).rglob("*.py")):
            h.update(f.read_bytes())
    return h.hexdigest()[:12]


def bench(batch_path: Path, runs: int, config: str, root: Path):
    batch = load_batch(batch_path)
    batch.runs = runs
    out = root / config
    cluster = None
    kw: dict = {}
    if config.startswith("dask"):
        import dask
        from distributed import LocalCluster
        # daskN: workers as docs/cosim.md "Batch engine and start-up" recommends (one thread, the statistical
        # profiler off); daskNprof: Dask's defaults (its profiler samples every 10 ms)
        profiled = config.endswith("prof")
        n = int(config[4:].removesuffix("prof") or 2)
        dask.config.set({"distributed.worker.profile.enabled": profiled})
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=":0", silence_logs=40)
        kw["scheduler"] = cluster.scheduler_address
    else:
        kw["workers"] = int(config[5:] or 1)
    arrivals: list[float] = []           # when each run's result reached the batch
    orig = RowBook.on_result

    def timed(self, *a, **k):
        orig(self, *a, **k)
        arrivals.append(time.perf_counter())

    RowBook.on_result = timed
    try:
        t0 = time.perf_counter()
        res = run_batch(batch, out, progress=False, **kw)
        wall = time.perf_counter() - t0
    finally:
        RowBook.on_result = orig
        if cluster is not None:
            cluster.close()
    t = res.table
    mean_run = float(t["wall_time_s"].mean())
    workers = int(config.removeprefix("local").removeprefix("dask").removesuffix("prof") or 1)
    # steady state: between the first and the last result each worker runs back to back, so
    # (last - first) x workers / (results - 1) is the time per run; less the run's own wall time,
    # what the engine adds to each run once it is going (start and end apart)
    steady = (1e3 * ((arrivals[-1] - arrivals[0]) * workers / (len(arrivals) - 1) - mean_run)
              if len(arrivals) > workers else float("nan"))
    return {
        "config": config,
        "runs": len(t),
        "wall_s": wall,
        "runs_per_min": 60.0 * len(t) / wall,
        "mean_run_s": mean_run,
        "workers": workers,
        "steady_ms": steady,
        "start_s": arrivals[0] - t0 - mean_run if arrivals else float("nan"),
        "end_s": wall - arrivals[-1] + t0 if arrivals else float("nan"),
        "errors": int((t["outcome"] == "error").sum()),
        "success_rate": float(res.summary.iloc[0]["success_rate"]),
        "table": t.drop(columns=[c for c in TIMING_COLUMNS if c in t.columns]),
    }


def bench_in_subprocess(batch_path: Path, runs: int, config: str, root: Path) -> dict:
    """One configuration in a fresh interpreter, as `cosim batch` would run it (its own worker
    start-up, the code as it is on disk now)."""
    import pickle
    import subprocess
    out = root / f"{config}.pkl"
    subprocess.run([sys.executable, __file__, "--one", config, "--runs", str(runs), "--batch", str(batch_path),
                    "--result", str(out)], check=True)
    with open(out, "rb") as f:
        return pickle.load(f)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=Path, action="append", default=None,
                    help="batch file (repeatable; default the seed family and the oncoming-flow comparison)")
    ap.add_argument("--runs", type=int, default=60)
    ap.add_argument("--configs", default="local1,local2,dask2,dask2prof",
                    help="comma-separated: localN (N worker processes), daskN (LocalCluster of N, "
                         "profiler off), daskNprof (the same with Dask's profiler on)")
    ap.add_argument("--repeat", type=int, default=1,
                    help="run the configurations this many times (interleaved) and keep each one's fastest")
    ap.add_argument("--write", action="store_true", help="replace the ## Batch section of bench/RESULTS.md")
    ap.add_argument("--one", help=argparse.SUPPRESS)       # internal: run one configuration
    ap.add_argument("--result", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one:
        import pickle
        with tempfile.TemporaryDirectory(prefix="bench_batch_") as tmp:
            r = bench(args.batch[0], args.runs, args.one, Path(tmp))
        with open(args.result, "wb") as f:
            pickle.dump(r, f)
        return 0

    batches = args.batch or [ROOT / "scenarios" / "batch_seed_family.yaml",
                             ROOT / "scenarios" / "batch_compare_oncoming_flow.yaml"]
    lines = ["## Batch", "",
             f"Command: `python bench/bench_batch.py --runs {args.runs} --configs {args.configs}"
             + (f" --repeat {args.repeat}` (the fastest of {args.repeat} interleaved repetitions)"
                if args.repeat > 1 else "`")
             + f" ({os.cpu_count()} cores, Python {platform.python_version()}, "
             f"{time.strftime('%Y-%m-%d', time.gmtime())}).", ""]
    identical = True
    for b in batches:
        same, text = bench_family(b, args)
        identical &= same
        lines += text
    lines += ["Each configuration ran in a fresh interpreter; wall time covers the whole batch (worker "
              "start-up, the scenario files, journal and tables). `mean run` is the wall time of one "
              "run inside its worker: on this shared 2-core VM it rises when other jobs compete for the "
              "cores, which caps the speed-up below 2. `overhead/run` = wall x workers / runs - mean "
              "run (target <= 50 ms): everything the batch adds, its start and end spread over its "
              "runs. `steady overhead/run` = (last result - first result) x workers / (runs - 1) - "
              "mean run: what each run costs beyond its own wall time once the workers are going "
              "(shipping the task and the result, journal, the worker's scenario check and SUMO "
              "reload). `start` = first result - one mean run (worker start-up: the fork server's "
              "imports, planning the runs); `end` = after the last result (tables, batch.json). "
              "`load after` is the 1-minute load average when the "
              "configuration finished (2.0 = both cores busy).", ""]
    text = "\n".join(lines)
    print(text)
    if args.write:
        path = ROOT / "bench" / "RESULTS.md"
        old = path.read_text(encoding="utf-8") if path.is_file() else "# Benchmarks\n\n"
        m = re.search(r"^## Batch\n.*?(?=^## |\Z)", old, flags=re.S | re.M)
        new = old[:m.start()] + text + "\n" + old[m.end():] if m else old.rstrip("\n") + "\n\n" + text + "\n"
        path.write_text(new, encoding="utf-8")
        print(f"wrote {path}")
    return 0 if identical else 1


def bench_family(batch: Path, args) -> tuple[bool, list[str]]:
    """Every configuration on one batch file: (tables identical, the section's lines)."""
    load = os.getloadavg()[0]
    code_at_start = source_hash()
    configs = [c.strip() for c in args.configs.split(",")]
    best: dict[str, dict] = {}
    with tempfile.TemporaryDirectory(prefix="bench_batch_") as tmp:
        for _ in range(max(1, args.repeat)):
            for config in configs:
                r = bench_in_subprocess(batch, args.runs, config, Path(tmp))
                r["overhead_ms"] = 1e3 * (r["wall_s"] * r["workers"] / max(r["runs"], 1)
                                          - r["mean_run_s"])
                print(f"{batch.stem} {r['config']:8s} {r['runs']} runs in {r['wall_s']:.1f} s: "
                      f"{r['runs_per_min']:.1f} runs/min (mean run {r['mean_run_s']:.3f} s, "
                      f"overhead {r['overhead_ms']:.0f} ms/run: steady {r['steady_ms']:.0f} ms/run, "
                      f"start {r['start_s']:.2f} s, end {r['end_s']:.2f} s; {r['errors']} errors)", flush=True)
                r["code"] = source_hash()
                r["load"] = os.getloadavg()[0]
                if config not in best or r["wall_s"] < best[config]["wall_s"]:
                    best[config] = r
    results = [best[c] for c in configs]
    differences = _differences(results)
    code_changed = any(r["code"] != code_at_start for r in results)
    if code_changed:
        print("WARNING: the project's code changed while the benchmark ran; the comparison is void")
    base = results[0]["runs_per_min"]
    name = batch.relative_to(ROOT) if batch.is_relative_to(ROOT) else batch
    lines = [f"### `{name}`", "", f"Load average {load:.1f} at the start.", "",
             "| configuration | runs | wall (s) | runs/min | mean run (s) | overhead/run (ms) "
             "| steady overhead/run (ms) | start (s) | end (s) | errors | speed-up vs first | load after |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in results:
        lines.append(f"| {r['config']} | {r['runs']} | {r['wall_s']:.1f} | {r['runs_per_min']:.1f} | "
                     f"{r['mean_run_s']:.3f} | {r['overhead_ms']:.0f} | {r['steady_ms']:.0f} | "
                     f"{r['start_s']:.2f} | {r['end_s']:.2f} | {r['errors']} | "
                     f"{r['runs_per_min'] / base:.2f} | {r['load']:.1f} |")
    lines += ["", f"Tables identical across configurations (wall and planner times aside): "
                  f"{'yes' if not differences else 'NO (' + '; '.join(differences) + ')'}. "
                  f"Success rate of the family: {results[0]['success_rate']:.3f}."
                  + (" (The project's code changed while the benchmark ran.)" if code_changed else ""),
              ""]
    return not differences, lines


def _differences(results: list[dict]) -> list[str]:
    ref = results[0]["table"]
    out = []
    for r in results[1:]:
        cols, runs = [], set()
        for col in ref.columns:
            x, y = ref[col], r["table"][col]
            diff = ~((x == y) | (x.isna() & y.isna()))
            if diff.any():
                cols.append(col)
                runs |= set(ref["run"][diff])
        if cols:
            out.append(f"{r['config']}: {len(runs)} runs differ in {', '.join(cols)}")
    return out


if __name__ == "__main__":
    sys.exit(main())
