"""Start-up: what a command costs beyond its own work, against a bare `import libsumo`.

    .venv/bin/python bench/bench_startup.py [--reps 5]

Each figure is the median of `reps` fresh interpreters, interleaved: `python -c "import
libsumo"` (the floor of any run), `cosim validate` of a scenario and a batch file (target
< 0.3 s), `cosim search` of a broken file and `cosim estimate` of a directory that does not
exist (both reported before the run modules and the local workers start), and `cosim run`
of scenarios/seed_oncoming_car.yaml, whose overhead is the process wall time less the run's
own `wall_time_s` (target <= 1.5x the bare import).

`import libsumo, osqp` is the floor of a run with the QP planner: osqp imports scipy.sparse
(whose array-API layer imports every numpy submodule) and jinja2, none of which the project
can defer.

The packages are byte-compiled first (`make bytecode`), as pip does for a regular install: an
editable install is not, and with PYTHONDONTWRITEBYTECODE set (as on the CI machine) every
command would otherwise recompile the project's modules.
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PY = sys.executable


def timed(cmd: list[str], expect: int = 0) -> float:
    """Wall time of `cmd` in a fresh process, which must exit with status `expect`."""
    t0 = time.perf_counter()
    done = subprocess.run(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    if done.returncode != expect:
        raise SystemExit(f"{cmd}: exit status {done.returncode}, expected {expect}")
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=5)
    a = ap.parse_args()
    scn = ROOT / "scenarios" / "seed_oncoming_car.yaml"
    fam = ROOT / "scenarios" / "batch_seed_family.yaml"
    subprocess.run([PY, "-m", "compileall", "-q", "cosim", "ego", "sumo_net"], cwd=ROOT, check=True)
    bare, solver, py, validate, run_wall, run_own, search, estimate = ([] for _ in range(8))
    with tempfile.TemporaryDirectory(prefix="bench_startup_") as tmp:
        out = Path(tmp) / "run"
        bad = Path(tmp) / "bad_search.yaml"       # a broken search file: exit status 2
        bad.write_text("runs: -1\n")
        for _ in range(a.reps + 1):            # the first round warms the file cache
            py.append(timed([PY, "-c", "pass"]))
            bare.append(timed([PY, "-c", "import libsumo"]))
            solver.append(timed([PY, "-c", "import libsumo, osqp"]))
            validate.append(timed([PY, "-m", "cosim", "validate", str(scn), str(fam)]))
            run_wall.append(timed([PY, "-m", "cosim", "run", str(scn), "--out", str(out),
                                   "--force"]))
            run_own.append(json.loads((out / "summary.json").read_text())["wall_time_s"])
            search.append(timed([PY, "-m", "cosim", "search", str(bad), "--out",
                                 str(Path(tmp) / "search")], expect=2))
            estimate.append(timed([PY, "-m", "cosim", "estimate", str(Path(tmp) / "no_search"),
                                   "--runs", "10"], expect=2))
    med = lambda v: statistics.median(v[1:])      # noqa: E731
    over = [w - o for w, o in zip(run_wall, run_own, strict=True)]
    print(f"start-up, median of {a.reps} fresh interpreters (interleaved)")
    print(f"  python -c pass                      {med(py):6.3f} s")
    print(f"  python -c 'import libsumo'          {med(bare):6.3f} s")
    print(f"  python -c 'import libsumo, osqp'    {med(solver):6.3f} s = "
          f"{(med(solver) - med(py)) / (med(bare) - med(py)):.2f}x the bare import's own time")
    print(f"  cosim validate (scenario + batch)   {med(validate):6.3f} s   (target < 0.3 s)")
    print(f"  cosim search of a broken file       {med(search):6.3f} s   (reported before the run "
          f"modules load)")
    print(f"  cosim estimate of a missing DIR     {med(estimate):6.3f} s")
    print(f"  cosim run seed_oncoming_car         {med(run_wall):6.3f} s, of which the run "
          f"{med(run_own):.3f} s")
    print(f"  cosim run overhead (wall - run)     {med(over):6.3f} s = "
          f"{med(over) / med(bare):.2f}x the bare import   (target <= 1.5x)")
    print(f"                                      = {med(over) / med(solver):.2f}x "
          f"`import libsumo, osqp` (the floor with the QP planner)")


if __name__ == "__main__":
    main()
