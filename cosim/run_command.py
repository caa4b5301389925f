"""`cosim run` as a function: a scenario file, with its overrides, run into its output directory
exactly as the command runs it (docs/python.md): the same checks, the same refusals of a
non-empty or busy directory, the same files, `scenario.yaml` included."""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from . import outdir
from .errors import OutputError, storage_problem
from .outputs import copy_file
from .overrides import apply_overrides, refuse_batch_file, write_yaml_copy
from .run_options import SCENARIO_COPY, RunOptions
from .runner import run_scenario
from .scenario import load_scenario_dict, parse_scenario


@dataclass
class RunResult:
    summary: dict                # summary.json (docs/formats.md "Summary keys")
    out_dir: Path                # the run directory, with its run files


def run_file(scenario: str | Path, out_dir: str | Path | None = None, *,
             overrides: Sequence[str] = (), driver: str | None = None, force: bool = False,
             options: RunOptions | None = None) -> RunResult:
    """Run the scenario file `scenario` into `out_dir` (default runs/<scenario name>).

    `overrides`: "PATH=VALUE" assignments, as `--set` (docs/formats.md "Overrides"); `driver`:
    "planner" or "sumo", as `--driver`; `force`: as `--force`; `options`: what is written
    beyond the run files (figures, animation, SUMO's files; cosim/run_options.py). Bad input
    raises InputError (every problem, each naming the file and the field), a directory that
    cannot take the files OutputError; a run that fails is a result (outcome "error")."""
    path = Path(scenario)
    data = load_scenario_dict(path)
    refuse_batch_file(data, path)
    sets = list(overrides)
    source = str(path) + (" (with --set)" if sets else "")
    scn = parse_scenario(apply_overrides(data, sets, str(path)), source)
    opts = options if options is not None else RunOptions()
    out = Path(out_dir) if out_dir is not None else Path("runs") / outdir.run_dir_name(scn.name)
    with outdir.locked(out):
        outdir.prepare(out, opts.files(), force)
        try:
            if sets:        # the scenario as run: `cosim run DIR/scenario.yaml` reproduces it
                write_yaml_copy(out / SCENARIO_COPY, data, path, sets)
            else:
                copy_file(path, out / SCENARIO_COPY)
        except OSError as e:
            raise OutputError(f"{out}: cannot write {SCENARIO_COPY}: {storage_problem(e)}; "
                              f"nothing was run") from e
        summary = run_scenario(scn, out, driver=driver, options=opts)
    return RunResult(summary, out)
