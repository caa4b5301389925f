"""`cosim run FILE --set PATH=VALUE`: override scenario keys by their dotted paths, the paths of a
batch file's `vary` (docs/formats.md "Overrides"), and the check that FILE is not a batch file.

VALUE is read as YAML (`7` an integer, `22.5` a float, `sumo` a string, `[1, 2]` a list,
`null`), so an override is typed exactly as the same value written in the file. The overridden
scenario is then validated as the file would be: a bad path or a bad value is an InputError
(exit 2) naming the option and the field.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from .errors import InputError


def parse_assignment(text: str) -> tuple[str, Any]:
    """("a.b.c", value) of "a.b.c=VALUE"; InputError if it has no `=` or no path."""
    path, sep, raw = text.partition("=")
    path = path.strip()
    if not sep or not path:
        raise InputError(f"--set {text}: must be PATH=VALUE, e.g. simulation.seed=7")
    try:
        value = yaml.safe_load(raw) if raw.strip() else ""
    except yaml.YAMLError as e:
        what = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise InputError(f"--set {text}: VALUE is not a YAML value ({what})") from None
    return path, value


def apply_overrides(data: dict, assignments: list[str], source: str) -> dict:
    """`data` (a scenario mapping) with every "PATH=VALUE" of `assignments` set, in order.

    A path must address a key of the scenario, or a key of a mapping that the scenario schema
    accepts (an optional field the file leaves out, e.g. ego.mass); anything else is refused
    with the reason, naming the option."""
    from .batch.batch_file import MISSING, PathError, _walk, set_path

    problems: list[str] = []
    for text in assignments:
        try:
            path, value = parse_assignment(text)
        except InputError as e:
            problems += e.problems
            continue
        try:
            _, key, old = _walk(data, path)
        except PathError as e:
            problems.append(f"--set {path}: addresses nothing in {source} ({e.args[0]})")
            continue
        if old is MISSING and not _accepts(data, path, value):
            problems.append(f"--set {path}: addresses nothing in {source} (no key {key!r} "
                            f"there, and the scenario schema has no such field){_hint(path)}")
            continue
        set_path(data, path, value)
    if problems:
        raise InputError(problems)
    return data


def _hint(path: str) -> str:
    """" (did you mean 'driver'?)" for the unknown last key of a dotted path (cosim/key_hints.py);
    a vehicle's or flow's id stands where the model has a list item."""
    from .key_hints import did_you_mean
    from .scenario import Scenario

    parts = path.split(".")
    loc = tuple(0 if i == 1 and parts[0] in ("traffic", "flows") else p for i, p in enumerate(parts))
    return did_you_mean(Scenario, loc)


def _accepts(data: dict, path: str, value: Any) -> bool:
    """Whether setting the new key `path` gives no 'unknown key' problem."""
    import copy

    from pydantic import ValidationError

    from .batch.batch_file import set_path
    from .scenario import Scenario

    trial = copy.deepcopy(data)
    set_path(trial, path, value)
    try:
        Scenario.model_validate(trial)
    except ValidationError as e:
        parts = path.split(".")     # the leaf, or a section set_path added on the way
        return not any(er["type"] == "extra_forbidden" and str(er["loc"][-1]) in parts
                       for er in e.errors())
    return True


def refuse_batch_file(data: Any, path: Path) -> None:
    """InputError if the YAML of `path` is a batch file (given to `cosim run`)."""
    from .batch.batch_file import looks_like_batch

    if looks_like_batch(data):
        raise InputError(f"{path}: this is a batch file (it names a base scenario: "
                         f"scenario: {data['scenario']}); run it with `cosim batch {path}`")


def write_yaml_copy(path: Path, data: dict, source: Path, assignments: list[str]) -> None:
    """The overridden scenario `data` as YAML at `path` (atomically), headed by where it came
    from: `cosim run` of that file reproduces the run."""
    from .outputs import atomic_write_text

    head = f"# {source} with --set {' --set '.join(assignments)}\n"
    atomic_write_text(path, head + yaml.safe_dump(data, sort_keys=False, allow_unicode=True))
