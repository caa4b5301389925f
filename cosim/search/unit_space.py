"""The unit cube a search and the failure estimate work in (docs/formats.md "Search file"):
every varied path is a unit number u in [0, 1] that its distribution maps to a value, the same
inverse CDF a batch samples with (cosim/batch/sampling.py), so that a search explores exactly
the family a batch samples, and the family's own density in these coordinates is uniform on
the cube (what importance sampling weighs against, cosim/search/rare_event.py).

`to_unit` is the other way: a value back to its u (the CDF; for a discrete value, the middle
of its cell), to place the runs a search found in the cube.
"""
from __future__ import annotations

from collections.abc import Sequence
from statistics import NormalDist
from typing import Any

import numpy as np

from ..batch.sampling import Discrete, Distribution, IntUniform, Normal, Uniform


def to_unit(d: Distribution, v: Any) -> float:
    """The unit number of value `v` of distribution `d` (its CDF; a cell's middle if discrete)."""
    if isinstance(d, Uniform):
        return 0.5 if d.hi == d.lo else float(np.clip((float(v) - d.lo) / (d.hi - d.lo), 0.0, 1.0))
    if isinstance(d, Normal):
        return 0.5 if d.std == 0 else float(NormalDist(d.mean, d.std).cdf(float(v)))
    if isinstance(d, IntUniform):
        return (int(v) - d.lo + 0.5) / d.count()
    if isinstance(d, Discrete):
        i = next((k for k, x in enumerate(d.values) if x == v), 0)
        return (i + 0.5) / len(d.values)
    raise TypeError(f"unknown distribution {d!r}")


def values_of(dists: dict[str, Distribution], u: Sequence[float]) -> dict[str, Any]:
    """{path: value} of a point of the unit cube (one coordinate per path, in `dists` order)."""
    return {p: d.from_unit(float(x)) for (p, d), x in zip(dists.items(), u, strict=True)}


def units_of(dists: dict[str, Distribution], values: dict[str, Any]) -> np.ndarray:
    """The point of the unit cube of {path: value}."""
    return np.array([to_unit(d, values[p]) for p, d in dists.items()], dtype=float)
