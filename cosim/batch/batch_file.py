"""Batch files: schema, validation and the dotted paths into a scenario.

A batch file (YAML, docs/formats.md "Batch file") names a base scenario, the number of runs, a
seed, a sampling method, the distributions of the varied paths and the paths to group the
summary by.
`load_batch` checks everything before any run starts and raises one `InputError` listing every
problem, each message ``FILE: FIELD: what is wrong``.

Dotted paths: ``traffic.<id>.<field>`` and ``flows.<id>.<field>`` address a vehicle or a flow by
its id; any other segment is a mapping key, or a list index (``traffic.lead.speed_changes.0.at``).
"""
from __future__ import annotations

import copy
import hashlib
import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, StrictInt, StrictStr, ValidationError

from ..errors import InputError
from ..scenario import Scenario, _describe, _pydantic_problems, parse_scenario, read_yaml
from .pair_checks import pair_problems, paired_problems
from .sampling import (
    Discrete,
    Distribution,
    IntUniform,
    Normal,
    Uniform,
    grid_size,
    range_count,
    range_values,
)

DIST_KINDS = ("uniform", "normal", "int_uniform", "choice", "range")
MAX_RUNS = 100_000          # runs of one batch (each is planned, written and journalled)
MAX_VALUES = 100_000        # listed values of one range
# paths the batch sets itself, per run
RESERVED_PATHS = {"simulation.seed": "each run's seed is derived from the batch `seed`; vary that instead"}
VARIANT = "variant"     # the runs table's column of a batch with `variants`: the variant's name


# ---------------------------------------------------------------------------------- paths

class PathError(KeyError):
    """A dotted path that addresses nothing; `args[0]` says where it stopped."""


def _child(node: Any, key: str, by_id: bool) -> tuple[Any, Any]:
    """(container key or index, child) of `node` for one path segment; PathError if none."""
    if isinstance(node, dict):
        if key in node:
            return key, node[key]
        raise PathError(f"no key {key!r}" + (f" (keys: {', '.join(map(str, node))})" if node else ""))
    if isinstance(node, list):
        if by_id:
            for i, item in enumerate(node):
                if isinstance(item, dict) and str(item.get("id")) == key:
                    return i, item
        if key.isdigit() and int(key) < len(node):
            return int(key), node[int(key)]
        if by_id:
            ids = [str(it.get("id")) for it in node if isinstance(it, dict) and "id" in it]
            raise PathError(f"no id {key!r}" + (f" (ids: {', '.join(ids)})" if ids else " (the list is empty)"))
        raise PathError(f"no index {key} (the list has {len(node)} items)")
    raise PathError(f"{key!r} under a {type(node).__name__} value")


def _walk(data: dict, path: str, create: bool = False) -> tuple[Any, Any, Any]:
    """(parent, key, value) at `path`; PathError naming the first segment that fails.

    A key missing from a mapping gives (that mapping, the missing key, MISSING), so callers can
    decide whether a new key is acceptable: the last segment (an optional field the scenario
    leaves out, `ego.mass`) or one before it (an optional section, `planner` of
    `planner.intervals`). With `create`, the missing sections are added as empty mappings on
    the way and the walk goes on to the last segment. Nothing is created under `traffic` and
    `flows`: a vehicle or flow, and what it nests, must be in the scenario.
    """
    parts = path.split(".")
    if not path or any(p == "" for p in parts):
        raise PathError("empty segment")
    node: Any = data
    parent: Any = None
    key: Any = None
    for depth, part in enumerate(parts):
        by_id = depth == 1 and parts[0] in ("traffic", "flows")
        try:
            key, child = _child(node, part, by_id)
        except PathError as e:
            last = depth == len(parts) - 1
            if not isinstance(node, dict) or not (last or parts[0] not in ("traffic", "flows")):
                where = ".".join(parts[:depth]) or "the scenario"
                raise PathError(f"at {where}: {e.args[0]}") from None
            if last or not create:
                return node, part, MISSING
            key, child = part, node.setdefault(part, {})
        parent, node = node, child
    return parent, key, node


class _Missing:
    def __repr__(self) -> str:
        return "MISSING"


MISSING = _Missing()


def set_path(data: dict, path: str, value: Any) -> None:
    """Set the value at a dotted path in place (a missing mapping key is created, and so are the
    sections before it: `planner.intervals` in a scenario without `planner`)."""
    parent, key, _ = _walk(data, path, create=True)
    parent[key] = value


def with_values(base: dict, values: dict[str, Any]) -> dict:
    """A deep copy of `base` with every {path: value} set."""
    data = copy.deepcopy(base)
    for p, v in values.items():
        set_path(data, p, copy.deepcopy(v))
    return data


# ---------------------------------------------------------------------------------- schema

class _BatchModel(BaseModel):
    model_config = ConfigDict(extra="forbid")

    scenario: StrictStr
    runs: StrictInt | None = Field(None, ge=1)
    seed: StrictInt = Field(0, ge=0)
    sampling: Literal["random", "lhs", "grid"] = "random"
    vary: dict[StrictStr, Any] = Field(default_factory=dict)
    group_by: list[StrictStr] = Field(default_factory=list)
    pair_by: list[StrictStr] = Field(default_factory=list)
    paired: list[StrictStr] = Field(default_factory=list)
    variants: dict[StrictStr, dict[StrictStr, Any]] | None = None
    name: StrictStr | None = None
    description: StrictStr | None = None


@dataclass
class Batch:
    """A validated batch file."""

    path: Path                      # the batch file
    raw: dict                       # its YAML, as written
    scenario_path: Path             # the base scenario file
    base: dict                      # the base scenario's YAML
    runs: int
    seed: int
    sampling: str
    vary: dict[str, Distribution]   # in file order
    group_by: list[str] = field(default_factory=list)
    name: str = ""
    pair_by: list[str] = field(default_factory=list)
    pair_size: int = 1              # runs per sampled point: the combinations of paired values
    paired: list[str] = field(default_factory=list)   # grid runs differing only in these share a seed
    variants: dict[str, dict] = field(default_factory=dict)   # name -> {path: value}, file order

    @property
    def points(self) -> int:
        """The sampled points (runs / pair_size; = runs without pair_by)."""
        return self.runs // self.pair_size

    def fingerprint(self) -> str:
        """A hash of everything that determines the runs (batch settings and base scenario).

        The number of runs is left out for random and grid sampling: run i's values and seed
        depend on i alone, so a batch with more runs extends one with fewer (`--resume`). A
        Latin hypercube depends on its size: there it is part of the hash."""
        what = {"seed": self.seed, "sampling": self.sampling, "vary": self.raw.get("vary", {}),
                "base": self.base, "pair_by": self.pair_by}
        if self.sampling == "lhs":
            what["runs"] = self.runs
        if self.paired:
            what["paired"] = self.paired
        if self.variants:
            what["variants"] = self.variants
        blob = json.dumps(what, sort_keys=True, default=str)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _finite(*vs: Any) -> bool:
    return all(math.isfinite(v) for v in vs)


def parse_distribution(spec: Any, where: str) -> tuple[Distribution | None, list[str]]:
    """A distribution from its batch-file form; (None, problems) if it is wrong."""
    kinds = ", ".join(DIST_KINDS)
    if not isinstance(spec, dict) or len(spec) != 1:
        return None, [f"{where}: must be a mapping with exactly one of {kinds} (got {spec!r})"]
    (kind, arg), = spec.items()
    w = f"{where}.{kind}"
    if kind == "uniform" or kind == "int_uniform":
        if not (isinstance(arg, list) and len(arg) == 2 and all(_is_num(a) for a in arg)):
            return None, [f"{w}: must be [lo, hi], two numbers (got {arg!r})"]
        lo, hi = arg
        if not _finite(lo, hi):
            return None, [f"{w}: lo and hi must be finite numbers (got {arg!r})"]
        if lo > hi:
            return None, [f"{w}: lo > hi ({lo} > {hi})"]
        if kind == "uniform":
            return Uniform(float(lo), float(hi)), []
        if not all(isinstance(a, int) for a in arg):
            return None, [f"{w}: lo and hi must be integers (got {arg!r})"]
        return IntUniform(lo, hi), []
    if kind == "normal":
        if not isinstance(arg, dict):
            return None, [f"{w}: must be {{mean: M, std: S}} (got {arg!r})"]
        problems = []
        extra = set(arg) - {"mean", "std", "min", "max"}
        if extra:
            problems.append(f"{w}: unknown keys {sorted(extra)} (allowed: mean, std, min, max)")
        for k in ("mean", "std"):
            if k not in arg:
                problems.append(f"{w}.{k}: required")
        for k in ("mean", "std", "min", "max"):
            if k in arg and not _is_num(arg[k]):
                problems.append(f"{w}.{k}: must be a number (got {arg[k]!r})")
        if problems:
            return None, problems
        bad = [k for k in ("mean", "std", "min", "max") if k in arg and not _finite(arg[k])]
        if bad:
            return None, [f"{w}.{k}: must be a finite number (got {arg[k]!r})" for k in bad]
        if arg["std"] < 0:
            return None, [f"{w}.std: must be >= 0 (got {arg['std']})"]
        if "min" in arg and "max" in arg and arg["min"] > arg["max"]:
            return None, [f"{w}: min > max ({arg['min']} > {arg['max']})"]
        return Normal(float(arg["mean"]), float(arg["std"]), arg.get("min"), arg.get("max")), []
    if kind == "choice":
        if not isinstance(arg, list) or not arg:
            return None, [f"{w}: must be a non-empty list of values (got {arg!r})"]
        non_finite = [i for i, v in enumerate(arg) if isinstance(v, float) and not math.isfinite(v)]
        if non_finite:
            return None, [f"{w}[{i}]: must be a finite number (got {arg[i]!r})" for i in non_finite]
        return Discrete(tuple(arg), "choice"), []
    if kind == "range":
        if not (isinstance(arg, list) and len(arg) == 3 and all(_is_num(a) for a in arg)):
            return None, [f"{w}: must be [lo, hi, step], three numbers (got {arg!r})"]
        lo, hi, step = arg
        if not _finite(lo, hi, step):
            return None, [f"{w}: lo, hi and step must be finite numbers (got {arg!r})"]
        if step <= 0:
            return None, [f"{w}: step must be > 0 (got {step})"]
        if lo > hi:
            return None, [f"{w}: lo > hi ({lo} > {hi})"]
        n = range_count(lo, hi, step)
        if n > MAX_VALUES:
            return None, [f"{w}: {n:.3g} values, more than {MAX_VALUES}: use a larger step"]
        return Discrete(tuple(range_values(lo, hi, step)), "range"), []
    return None, [f"{where}: unknown distribution {kind!r} (one of {kinds})"]


# pydantic errors that say a value has the wrong kind (not a number, not one of the names, not
# finite...): a varied value with one of these makes every run that draws it invalid. A value out
# of bounds (a negative speed) or inconsistent with the rest (an overlap) stays a run that fails.
TYPE_ERRORS = frozenset({
    "float_type", "float_parsing", "int_type", "int_parsing", "int_from_float", "finite_number",
    "string_type", "bool_type", "bool_parsing", "literal_error", "list_type", "dict_type",
    "model_type", "model_attributes_type", "string_pattern_mismatch", "extra_forbidden"})
MAX_TRIALS = 1000           # distinct non-numeric choice values checked


def _stand_ins(kind: str, d: Distribution, spec_arg: Any) -> list[tuple[str, Any]]:
    """(where, value) pairs that stand for every kind of value `d` can give: its ends and a
    fractional draw for numeric distributions; for a choice, one value of each numeric kind
    and every distinct other value."""
    if kind != "choice":
        vals = [d.from_unit(0.0), d.from_unit(1.0 - 1e-12), d.from_unit(1 / math.pi)]
        return [("", v) for v in dict.fromkeys(vals)]
    out: list[tuple[str, Any]] = []
    seen: set[Any] = set()
    for i, v in enumerate(spec_arg):
        if _is_num(v):
            key: Any = (type(v), float(v).is_integer())
        else:
            try:
                key = (type(v), v)
                hash(key)
            except TypeError:
                key = (type(v), i)
        if key not in seen and len(seen) < MAX_TRIALS:
            seen.add(key)
            out.append((f"[{i}]", v))
    return out


def type_problem(base: dict, path: str, stand_ins: list[tuple[str, Any]], where: str) -> str | None:
    """The problem of a varied path whose distribution gives a value of the wrong kind for it
    (None if every stand-in has the right kind)."""
    for at, v in stand_ins:
        try:
            Scenario.model_validate(with_values(base, {path: v}))
        except ValidationError as e:
            err = next((er for er in e.errors() if er["type"] in TYPE_ERRORS), None)
            if err is not None:
                what = _describe(err)
                if err["type"] == "extra_forbidden":
                    what += f" {err['loc'][-1]!r}"
                return f"{where}{at}: {what}"
    return None


def looks_like_batch(data: Any) -> bool:
    """True for the YAML of a batch file (vs a scenario file, which has no `scenario` key): a
    mapping with a `scenario` path."""
    return isinstance(data, dict) and isinstance(data.get("scenario"), str)


def load_batch(path: str | Path,
               load_scenario: Callable[[Path], dict] | None = None,
               parse: Callable[[dict, str], Any] | None = None,
               data: dict | None = None) -> Batch:
    """Read and check a batch file; InputError listing every problem.

    `load_scenario` and `parse` default to cosim.scenario.load_scenario_dict / parse_scenario.
    `data`: the batch settings already read from `path` (a search file less its own keys,
    cosim/search/search_file.py), instead of reading the file.
    """
    if load_scenario is None:
        from ..scenario import load_scenario_dict
        load_scenario = load_scenario_dict
    if parse is None:
        parse = parse_scenario
    path = Path(path)
    src = str(path)
    raw = read_yaml(path) if data is None else data
    if not isinstance(raw, dict):
        raise InputError(f"{src}: (file): must be a mapping of batch settings (got {type(raw).__name__})")
    try:
        m = _BatchModel.model_validate(raw)
    except ValidationError as e:
        raise InputError(_pydantic_problems(src, e, _BatchModel)) from None

    scenario_path = (path.parent / m.scenario)
    if not scenario_path.exists():
        raise InputError(f"{src}: scenario: file not found: {scenario_path}")
    if scenario_path.is_dir():      # other non-files (pipes, devices): refused when it is read
        raise InputError(f"{src}: scenario: {scenario_path} is a directory, not a file")
    base = load_scenario(scenario_path)
    try:
        parse(copy.deepcopy(base), str(scenario_path))
    except InputError as e:
        raise InputError([f"{src}: scenario: the base scenario {scenario_path} is invalid"] + e.problems) from None

    dists, problems = _distributions(m.vary, base, scenario_path, parse, src)
    problems += pair_problems(m.pair_by, m.vary, dists, src)
    runs, more = _run_count(m, {p: d for p, d in dists.items() if p not in m.pair_by}, src)
    problems += more
    pair_by, group_by, variants = list(m.pair_by), list(m.group_by), dict(m.variants or {})
    if m.variants is not None:
        problems += _variant_problems(m, base, scenario_path, parse, src)
        # a paired design over the variants' names: each point once per variant (its values
        # set in plan.plan_run), on the same draws and seed
        dists = {VARIANT: Discrete(tuple(variants), "choice"), **dists}
        pair_by, group_by = [VARIANT], group_by or [VARIANT]
    pair_size = math.prod(dists[p].count() or 1 for p in pair_by if p in dists)
    if runs * pair_size > MAX_RUNS and not more:
        problems.append(f"{src}: runs: {runs} points x {pair_size} paired values = "
                        f"{runs * pair_size} runs, more than the {MAX_RUNS} a batch may have")
    for i, g in enumerate(m.group_by):
        if g not in m.vary and not (g == VARIANT and m.variants is not None):
            problems.append(f"{src}: group_by[{i}]: {g!r} is not a varied path"
                            + (f" (varied: {', '.join(m.vary)})" if m.vary else " (nothing is varied)")
                            + (f" (or {VARIANT!r}, with variants)" if m.variants is not None else ""))
    problems += paired_problems(m.paired, m.pair_by, m.sampling, m.vary, src)
    if problems:
        raise InputError(problems)
    name = m.name or path.stem
    return Batch(path=path, raw=raw, scenario_path=scenario_path, base=base,
                 runs=runs * pair_size, seed=m.seed, sampling=m.sampling, vary=dists,
                 group_by=group_by, name=name, pair_by=pair_by,
                 pair_size=pair_size, paired=list(m.paired), variants=variants)


def _variant_problems(m: _BatchModel, base: dict, scenario_path: Path,
                      parse: Callable[[dict, str], Any], src: str) -> list[str]:
    """The problems of `variants`: named sets of {path: value} that each sampled point is run
    with (docs/formats.md "Variants"); each path addresses the base scenario, is not varied, and
    the base scenario with a variant's values is valid."""
    variants = m.variants or {}
    out: list[str] = []
    if not variants:
        out.append(f"{src}: variants: lists no variant; give at least one, e.g. "
                   f"{{default: {{}}, longer_stay: {{planner.max_time_in_left: 30}}}}")
    if m.pair_by or m.paired:
        key = "pair_by" if m.pair_by else "paired"
        out.append(f"{src}: variants and {key}: choose one (variants pair the runs of each "
                   f"point by named sets of values; vary the paths of {key} inside them)")
    for name, values in variants.items():
        where = f"{src}: variants[{name}]"
        if not name.strip():
            out.append(f"{src}: variants: a variant's name is empty")
        bad = False
        for p in values:
            if p in RESERVED_PATHS:
                out.append(f"{where}.{p}: cannot be set: {RESERVED_PATHS[p]}")
                bad = True
            elif p in m.vary:
                out.append(f"{where}.{p}: is varied too (vary[{p}]); set it in vary or in the "
                           f"variants, not both")
                bad = True
            else:
                try:
                    _walk(base, p)
                except PathError as e:
                    out.append(f"{where}.{p}: addresses nothing in the base scenario "
                               f"{scenario_path} ({e.args[0]})")
                    bad = True
        if bad:
            continue
        try:
            parse(with_values(base, values), f"{scenario_path} with variant {name}")
        except InputError as e:
            out += [f"{where}: the base scenario with it is invalid"] + e.problems
    return out


def _distributions(vary: dict[str, Any], base: dict, scenario_path: Path,
                   parse: Callable[[dict, str], Any], src: str
                   ) -> tuple[dict[str, Distribution], list[str]]:
    """({path: distribution} of the valid `vary` entries, the problems of the others)."""
    problems: list[str] = []
    dists: dict[str, Distribution] = {}
    for p, spec in vary.items():
        where = f"{src}: vary[{p}]"
        if p in RESERVED_PATHS:
            problems.append(f"{where}: cannot be varied: {RESERVED_PATHS[p]}")
            continue
        d, probs = parse_distribution(spec, where)
        problems += probs
        try:
            _, key, value = _walk(base, p)
        except PathError as e:
            problems.append(f"{where}: addresses nothing in the base scenario {scenario_path} ({e.args[0]})")
            continue
        if d is None:
            continue
        (kind, arg), = spec.items()
        stand_ins = _stand_ins(kind, d, arg)
        if value is MISSING:
            # an optional field the base scenario leaves out (e.g. ego.mass): accept it if the
            # scenario schema does for one of the values
            first = None
            for _, v in stand_ins:
                try:
                    parse(with_values(base, {p: v}), str(scenario_path))
                    break
                except InputError as e:
                    first = first or e.problems[0]
            else:
                problems.append(f"{where}: addresses nothing in the base scenario {scenario_path} "
                                f"(no key {key!r}; setting it gives: {first})")
                continue
        if parse is parse_scenario:
            bad = type_problem(base, p, stand_ins, f"{where}.{kind}")
            if bad:
                problems.append(bad)
                continue
        dists[p] = d
    return dists, problems


def _run_count(m: _BatchModel, dists: dict[str, Distribution], src: str) -> tuple[int, list[str]]:
    """(number of runs, problems of `runs` and of a grid)."""
    problems: list[str] = []
    if m.sampling == "grid":
        for p, d in dists.items():
            n = d.count()
            if n is None:
                problems.append(f"{src}: vary[{p}]: {d.describe()} has no grid values; "
                                f"with sampling: grid use range, choice or int_uniform")
            elif n > MAX_VALUES:
                problems.append(f"{src}: vary[{p}]: {d.describe()}, more than the {MAX_VALUES} "
                                f"values a grid may list")
        cells = grid_size([d for d in dists.values() if d.count() is not None])
        if m.runs is None and cells > MAX_RUNS:
            problems.append(f"{src}: sampling: grid: {cells:.3g} grid cells, more than the {MAX_RUNS} "
                            f"runs a batch may have (set runs, or vary fewer values)")
        runs = m.runs if m.runs is not None else cells
    else:
        if m.runs is None:
            problems.append(f"{src}: runs: required (with sampling: {m.sampling})")
        runs = m.runs or 0
    if m.runs is not None and m.runs > MAX_RUNS:
        problems.append(f"{src}: runs: at most {MAX_RUNS} runs per batch (got {m.runs}); "
                        f"split the family into several batches with different seeds")
    return runs, problems
