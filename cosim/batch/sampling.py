"""Sampling of scenario families: distributions, random / Latin-hypercube / grid designs, seeds.

Everything here is pure and deterministic: the same batch seed gives the same run seeds and the
same sampled values on every machine, whatever the number of workers or the order runs finish.

Distributions (one key each, as written in a batch file's ``vary``):

- ``{uniform: [lo, hi]}``       continuous uniform on [lo, hi]
- ``{normal: {mean: m, std: s}}`` normal; with ``min``/``max`` the normal truncated to
  [min, max] (scipy.stats.truncnorm: no mass on the bounds; mean and std are those of the
  untruncated normal, as scipy's loc and scale)
- ``{int_uniform: [lo, hi]}``   integers lo..hi, both included, equally likely
- ``{choice: [a, b, ...]}``     one of the listed values, equally likely
- ``{range: [lo, hi, step]}``   the values lo, lo+step, ... <= hi, equally likely (grid values)

Every distribution maps a unit number u in [0, 1) to a value (its inverse CDF), so random and
Latin-hypercube sampling share one code path; discrete ones also list their grid values.
Latin hypercubes are those scipy.stats.qmc.LatinHypercube draws (`lhs_unit`).

Paired designs (`pair_by`, `design`): the paired paths are left out of the sampling; each
sampled point is run once per combination of their values, with the same draws and the same
seed, so the runs of one point differ only in the paired values.
"""
from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from statistics import NormalDist
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np
# numpy is imported where a design is drawn, not here: checking a batch file (`cosim validate`)
# needs the distributions, not the draws (docs/cosim.md "Batch engine and start-up")

SAMPLING_METHODS = ("random", "lhs", "grid")

# spawn keys of the independent random streams derived from the batch seed
_KEY_RUN_SEED = 0
_KEY_RANDOM = 1
_KEY_LHS = 2


def _py(v: Any) -> Any:
    """numpy scalars -> plain Python values (for YAML, JSON and exact comparisons)."""
    np_ = sys.modules.get("numpy")     # not loaded: v cannot be a numpy scalar
    if np_ is not None and isinstance(v, np_.generic):
        return v.item()
    return v


@dataclass(frozen=True)
class Uniform:
    lo: float
    hi: float

    def from_unit(self, u: float) -> float:
        return float(self.lo + (self.hi - self.lo) * u)

    def grid_values(self) -> list | None:
        return None

    def describe(self) -> str:
        return f"uniform [{self.lo}, {self.hi}]"

    def count(self) -> int | None:
        return None          # continuous: no grid values


@dataclass(frozen=True)
class Normal:
    mean: float
    std: float
    min: float | None = None
    max: float | None = None

    @cached_property
    def _truncated(self) -> Any:
        """The frozen scipy.stats.truncnorm of the bounds (None without bounds)."""
        if self.min is None and self.max is None:
            return None
        from scipy.stats import truncnorm

        a = -math.inf if self.min is None else (self.min - self.mean) / self.std
        b = math.inf if self.max is None else (self.max - self.mean) / self.std
        return truncnorm(a, b, loc=self.mean, scale=self.std)

    def from_unit(self, u: float) -> float:
        u = min(max(u, 1e-12), 1.0 - 1e-12)
        if self.std == 0 or (self.min is not None and self.min == self.max):
            v = float(self.mean)
        elif self._truncated is not None:
            v = float(self._truncated.ppf(u))
        else:
            v = NormalDist(self.mean, self.std).inv_cdf(u)
        if self.min is not None:        # std = 0 outside the bounds, and ppf's last ulp
            v = max(v, self.min)
        if self.max is not None:
            v = min(v, self.max)
        return float(v)

    def grid_values(self) -> list | None:
        return None

    def describe(self) -> str:
        bounds = "" if self.min is None and self.max is None else \
            f" truncated to [{self.min if self.min is not None else '-inf'}, " \
            f"{self.max if self.max is not None else 'inf'}]"
        return f"normal mean {self.mean} std {self.std}{bounds}"

    def count(self) -> int | None:
        return None          # continuous: no grid values


@dataclass(frozen=True)
class Discrete:
    """choice / range / int_uniform: equally likely values."""

    values: tuple
    kind: str = "choice"

    def from_unit(self, u: float) -> Any:
        i = min(int(math.floor(u * len(self.values))), len(self.values) - 1)
        return _py(self.values[i])

    def grid_values(self) -> list | None:
        return [_py(v) for v in self.values]

    def describe(self) -> str:
        return f"{self.kind} of {len(self.values)} values"

    def count(self) -> int:
        return len(self.values)


@dataclass(frozen=True)
class IntUniform:
    """int_uniform: the integers lo..hi, equally likely, never listed unless a grid needs them
    (a range of 10**12 integers is a fine random draw). Same values as Discrete(lo..hi)."""

    lo: int
    hi: int

    def from_unit(self, u: float) -> int:
        n = self.count()
        return self.lo + min(int(math.floor(u * n)), n - 1)

    def grid_values(self) -> list | None:
        return list(range(self.lo, self.hi + 1))

    def describe(self) -> str:
        return f"int_uniform of {self.count()} values"

    def count(self) -> int:
        return self.hi - self.lo + 1


Distribution = Uniform | Normal | Discrete | IntUniform


def range_count(lo: float, hi: float, step: float) -> float:
    """How many values range_values(lo, hi, step) has (inf if too many to count), computed
    without listing them."""
    if all(isinstance(v, int) and not isinstance(v, bool) for v in (lo, hi, step)):
        return (hi - lo) // step + 1
    n = (hi - lo) / step + 1e-9
    return math.floor(n) + 1 if math.isfinite(n) else math.inf


def range_values(lo: float, hi: float, step: float) -> list:
    """lo, lo+step, ... up to hi included (with a tolerance for float steps); ints stay ints."""
    if isinstance(lo, int) and isinstance(hi, int) and isinstance(step, int) \
            and not any(isinstance(v, bool) for v in (lo, hi, step)):
        return list(range(lo, hi + 1, step))
    n = range_count(lo, hi, step)
    # round away the accumulated float noise (0.1 + 0.2 ...), keeping 12 significant digits
    return [float(f"{lo + k * step:.12g}") for k in range(int(n))]


# ---------------------------------------------------------------------------------- seeds

def run_seed(batch_seed: int, run: int) -> int:
    """The simulation seed of run `run`: derived from the batch seed and the run index only.

    A 31-bit non-negative integer (SUMO's --seed is an int).
    """
    import numpy as np

    ss = np.random.SeedSequence(int(batch_seed), spawn_key=(_KEY_RUN_SEED, int(run)))
    return int(ss.generate_state(1, np.uint32)[0] & 0x7FFFFFFF)


def _rng(batch_seed: int, *key: int) -> np.random.Generator:
    import numpy as np

    return np.random.default_rng(np.random.SeedSequence(int(batch_seed), spawn_key=tuple(key)))


# ---------------------------------------------------------------------------------- designs

def grid_size(dists: Sequence[Distribution]) -> int:
    """The number of cells of the full factorial grid, computed without listing them."""
    counts = [d.count() for d in dists]
    if any(c is None for c in counts):
        raise ValueError("a grid needs values to list: a continuous distribution has none")
    return math.prod(c for c in counts if c is not None)


def _grid_values(dists: Sequence[Distribution]) -> list[list]:
    values = []
    for d in dists:
        gv = d.grid_values()
        if gv is None:
            raise ValueError(f"{d.describe()} has no grid values")
        values.append(gv)
    return values


def grid_cell(values: Sequence[Sequence], i: int) -> tuple:
    """Cell i of the product of `values` (itertools.product's order: the first path varies
    slowest), without listing the others."""
    cell = []
    for vs in reversed(values):
        i, j = divmod(i, len(vs))
        cell.append(vs[j])
    return tuple(reversed(cell))


def lhs_unit(n: int, d: int, batch_seed: int) -> np.ndarray:
    """An n x d Latin-hypercube design on [0, 1)^d (McKay, Beckman & Conover 1979): each column
    has exactly one point in each of the n strata [k/n, (k+1)/n), a uniform jitter inside it.
    It depends on n: the first n points of a larger design are not a Latin hypercube, so an
    LHS batch cannot be extended.

    The draws are those of scipy.stats.qmc.LatinHypercube(d, rng=<the batch's generator>)
    .random(n) of scipy >= 1.15 (scramble on, no optimisation; tests/cosim/batch/
    test_batch_sampling.py checks they are equal), whatever scipy is installed; computed here
    because importing scipy.stats takes over a second of every LHS batch's start. The
    generator scipy spawns from the one it is given, an n x d uniform jitter, then one shuffle
    of the strata 1..n per dimension, (stratum - jitter) / n."""
    import numpy as np

    parent = _rng(batch_seed, _KEY_LHS).bit_generator
    seq = parent.seed_seq
    assert isinstance(seq, np.random.SeedSequence)     # _rng seeds it from one
    rng = np.random.Generator(type(parent)(seq.spawn(1)[0]))
    jitter = rng.uniform(size=(n, d))
    perms = np.tile(np.arange(1, n + 1), (d, 1))
    for i in range(d):
        rng.shuffle(perms[i, :])
    return (perms.T - jitter) / n


def random_unit(run: int, d: int, batch_seed: int) -> np.ndarray:
    """Run `run`'s d unit numbers: its own stream, independent of the number of runs."""
    return _rng(batch_seed, _KEY_RANDOM, int(run)).random(d)


def sample(dists: dict[str, Distribution], method: str, runs: int, batch_seed: int) -> list[dict]:
    """Sampled values of every run: a list (index = run) of {path: value}, in `dists` order."""
    paths = list(dists)
    ds = [dists[p] for p in paths]
    if method not in SAMPLING_METHODS:
        raise ValueError(f"unknown sampling method {method!r}")
    if not paths:
        return [{} for _ in range(runs)]
    if method == "grid":
        values, size = _grid_values(ds), grid_size(ds)
        return [dict(zip(paths, grid_cell(values, i % size), strict=True)) for i in range(runs)]
    if method == "lhs":
        units = lhs_unit(runs, len(ds), batch_seed)
    else:
        import numpy as np

        units = np.array([random_unit(i, len(ds), batch_seed) for i in range(runs)]).reshape(runs, len(ds))
    return [{p: d.from_unit(float(units[i, j])) for j, (p, d) in enumerate(zip(paths, ds, strict=True))}
            for i in range(runs)]


def pair_values(dists: dict[str, Distribution], pair_by: Sequence[str]) -> list[dict]:
    """Every combination of the paired paths' values, first path slowest ([{}] if none)."""
    if not pair_by:
        return [{}]
    values = _grid_values([dists[p] for p in pair_by])
    n = math.prod(len(v) for v in values)
    return [dict(zip(pair_by, grid_cell(values, k), strict=True)) for k in range(n)]


def design(dists: dict[str, Distribution], method: str, points: int, batch_seed: int,
           pair_by: Sequence[str] = ()) -> list[tuple[int, dict]]:
    """(point, {path: value}) of every run, index = run. Without `pair_by` each run is its own
    point (`sample`). With it, the other paths are sampled for `points` points and run
    point * K + k is point `point` with the k-th of the K combinations of paired values."""
    rest = {p: d for p, d in dists.items() if p not in pair_by}
    combos = pair_values(dists, pair_by)
    drawn = sample(rest, method, points, batch_seed)
    out = []
    for i, vals in enumerate(drawn):
        for combo in combos:
            merged = {p: combo[p] if p in combo else vals[p] for p in dists}
            out.append((i, merged))
    return out
