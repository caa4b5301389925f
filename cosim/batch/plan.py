"""Planning the runs of a batch: each run's seed, sampled values and resolved scenario, written
to DIR/scenarios/run_XXXXX.yaml so that `cosim run` of that file reproduces the run alone
(docs/formats.md "Batch file" and "Batch results")."""
from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from ..errors import InputError
from ..outputs import atomic_write_text
from .batch_file import VARIANT, Batch, with_values
from .sampling import design, grid_size, run_seed

SCENARIO_DIR = "scenarios"
# libyaml's safe dumper and loader when installed: the same documents, several times faster
_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


@dataclass
class RunPlan:
    run: int
    seed: int
    values: dict
    data: dict              # the resolved scenario
    error: str = ""         # why the scenario is invalid ("" if valid)
    source: str = ""        # its file, DIR/scenarios/run_XXXXX.yaml


def scenario_file(out_dir: Path, run: int) -> Path:
    return Path(out_dir) / SCENARIO_DIR / f"run_{run:05d}.yaml"


def scenario_files(runs: int) -> list[str]:
    """The scenario files of a batch of `runs` runs, relative to its directory."""
    return [f"{SCENARIO_DIR}/run_{i:05d}.yaml" for i in range(runs)]


def run_seeds(batch: Batch, runs: list[tuple[int, dict]]) -> list[int]:
    """Each run's simulation seed: `run_seed(seed, point)` (the point is the run itself without
    `pair_by`, sampling.design); with `paired`, the runs of a grid that differ only in the paired
    paths (in the same repetition of the grid) all get the seed of the first of them, so that
    they meet the same random draws (docs/formats.md "Batch file")."""
    if not batch.paired:
        return [run_seed(batch.seed, point) for point, _ in runs]
    cells = grid_size(list(batch.vary.values()))
    first: dict[tuple, int] = {}
    out = []
    for i, (_, vals) in enumerate(runs):
        key = (i // cells, tuple((p, repr(v)) for p, v in vals.items() if p not in batch.paired))
        out.append(run_seed(batch.seed, first.setdefault(key, i)))
    return out


def plan_runs(batch: Batch, out_dir: Path | None = None,
              parse: Callable[[dict, str], Any] | None = None, write: bool = True,
              keep: Callable[[int], bool] | None = None) -> list[RunPlan]:
    """Every run of the batch (with `keep`, those runs i with keep(i): a shard's, shards.py):
    its seed, sampled values and resolved scenario, validated with `parse` (default
    cosim.scenario.parse_scenario). The design and the seeds are those of the whole batch
    whatever `keep` leaves out. With `out_dir` and `write`, each resolved scenario is written
    to DIR/scenarios/run_XXXXX.yaml (also the invalid ones, to inspect)."""
    if parse is None:
        from ..scenario import parse_scenario
        parse = parse_scenario
    # paired designs: the runs of one point share its draws and its seed (sampling.design)
    runs = design(batch.vary, batch.sampling, batch.points, batch.seed, batch.pair_by)
    if out_dir is not None and write:
        (Path(out_dir) / SCENARIO_DIR).mkdir(parents=True, exist_ok=True)
    seeds = run_seeds(batch, runs)
    return [plan_run(batch, i, vals, out_dir, parse, write,
                     f"run {i} of batch {batch.path} (seed {batch.seed}, {batch.sampling})", seeds[i])
            for i, (_, vals) in enumerate(runs) if keep is None or keep(i)]


def plan_run(batch: Batch, i: int, vals: dict, out_dir: Path | None,
             parse: Callable[[dict, str], Any], write: bool, what: str, seed: int | None = None) -> RunPlan:
    """Run `i` of `batch` with the values `vals`: its seed (`seed`, default
    `run_seed(batch.seed, i)`), its resolved scenario (as `cosim run` of its file reads it back)
    written to DIR/scenarios/run_XXXXX.yaml under a comment `what` and the values, and validated."""
    seed = run_seed(batch.seed, i) if seed is None else seed
    over = vals
    if batch.variants and VARIANT in vals:
        # a variant's name stands for its values (docs/formats.md "Variants")
        over = {p: v for p, v in vals.items() if p != VARIANT} | batch.variants[vals[VARIANT]]
    data = with_values(batch.base, over)
    data.setdefault("simulation", {})
    if isinstance(data["simulation"], dict):
        data["simulation"]["seed"] = seed
    source = str(scenario_file(out_dir, i)) if out_dir is not None else f"{batch.path}#run{i}"
    header = f"# {what}; sampled: {json.dumps(vals, default=str)}\n"
    text = yaml.dump(data, Dumper=_DUMPER, sort_keys=False, allow_unicode=True)
    data = yaml.load(text, Loader=_LOADER)     # exactly what `cosim run` of that file reads
    if out_dir is not None and write:
        atomic_write_text(Path(source), header + text)
    err = ""
    try:
        parse(data, source)
    except InputError as e:
        err = "invalid scenario: " + "; ".join(e.problems)
    return RunPlan(i, seed, vals, data, err, source)
