"""The checks of a batch file's pairing keys: `pair_by` (paired designs, any sampling) and
`paired` (a grid's cells sharing their seeds); docs/formats.md "Batch file" and "Paired
designs"."""
from __future__ import annotations

from .sampling import Distribution


def pair_problems(pair_by: list[str], vary: dict, dists: dict[str, Distribution], src: str) -> list[str]:
    """The problems of `pair_by`: each entry a varied path, once, with listed values."""
    problems = []
    for i, p in enumerate(pair_by):
        where = f"{src}: pair_by[{i}]"
        if p not in vary:
            problems.append(f"{where}: {p!r} is not a varied path"
                            + (f" (varied: {', '.join(vary)})" if vary else " (nothing is varied)"))
        elif pair_by.index(p) != i:
            problems.append(f"{where}: {p!r} is listed twice")
        elif p in dists and dists[p].count() is None:
            problems.append(f"{where}: {p!r} is {dists[p].describe()}; a paired path needs "
                            f"listed values (choice, range or int_uniform)")
        elif p in dists and (dists[p].count() or 0) > 100:
            problems.append(f"{where}: {p!r} has {dists[p].count()} values; pair at most 100")
    return problems


def paired_problems(paired: list[str], pair_by: list[str], sampling: str, vary: dict,
                    src: str) -> list[str]:
    """`paired` names varied paths of a grid (docs/formats.md "Batch file")."""
    out = []
    if paired and pair_by:
        out.append(f"{src}: paired and pair_by: choose one (pair_by pairs the runs with any "
                   f"sampling; paired shares the seeds of a grid's cells)")
    if paired and sampling != "grid":
        out.append(f"{src}: paired: needs sampling: grid (the runs that differ only in the paired "
                   f"paths are the cells of a grid; got sampling: {sampling})")
    for i, g in enumerate(paired):
        if g not in vary:
            out.append(f"{src}: paired[{i}]: {g!r} is not a varied path")
    return out
