"""The failure probability of a family with rare failures, by importance sampling around the
failure region a search found (docs/formats.md "Rare failures").

In the unit cube of the varied paths (cosim/search/unit_space.py) the family's density is 1.
The proposal q is a defensive mixture: with probability `defensive` a draw of the family
itself, else a draw from one of the Gaussian kernels (truncated to the cube) centred on the
failures the search found, or on its worst runs if it found none. Each run i drawn from q has
the weight w_i = 1 / q(u_i), and

    p = mean(w_i * failed_i),   se = std(w_i * failed_i) / sqrt(n),

unbiased whatever the kernels, since q > 0 wherever the family is (the defensive share keeps
every weight below 1 / defensive). The 95 % interval is p +- 1.96 se once the runs hold at least
MIN_FAILURES failures; with fewer, the normal interval cannot be trusted and the interval is the
bound [0, CP(k, n) / defensive]: a draw fails with a probability of at least defensive * p, and
k failures in n draws bound that probability by the exact one-sided bound CP(k, n)
(cosim/batch/tables.py `upper_bound`). Plain sampling reaches the same standard error in
p (1 - p) / se^2 runs; the runs saved are those less the estimate's runs and the search's.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..batch.tables import Z95, upper_bound

DEFENSIVE = 0.1           # the family's own share of the proposal
SIGMA_MIN, SIGMA_MAX = 0.02, 0.25      # kernel widths, in unit-cube coordinates
MAX_CENTRES = 20
MIN_FAILURES = 10         # failures needed before the normal interval is given


@dataclass(frozen=True)
class Proposal:
    """The defensive mixture: `centres` (k x d) with one kernel width per coordinate."""

    centres: np.ndarray
    sigma: np.ndarray
    defensive: float = DEFENSIVE

    def _bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return (0.0 - self.centres) / self.sigma, (1.0 - self.centres) / self.sigma

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """n points of the unit cube drawn from the proposal."""
        from scipy.stats import truncnorm
        k, d = self.centres.shape
        family = rng.random(n) < self.defensive
        which = rng.integers(0, k, size=n)
        uniform = rng.random((n, d))
        a, b = self._bounds()
        kernel = truncnorm.rvs(a[which], b[which], loc=self.centres[which], scale=self.sigma,
                               size=(n, d), random_state=rng)
        return np.where(family[:, None], uniform, np.clip(kernel, 0.0, 1.0))

    def density(self, u: np.ndarray) -> np.ndarray:
        """q at each point (rows of `u`); the family's density is 1."""
        from scipy.stats import truncnorm
        u = np.atleast_2d(u)
        a, b = self._bounds()
        per = np.stack([truncnorm.pdf(u, a[j], b[j], loc=self.centres[j], scale=self.sigma).prod(axis=1)
                        for j in range(len(self.centres))])
        return self.defensive + (1.0 - self.defensive) * per.mean(axis=0)

    def to_dict(self) -> dict:
        return {"centres": self.centres.tolist(), "sigma": self.sigma.tolist(),
                "defensive": self.defensive}

    @classmethod
    def from_dict(cls, d: dict) -> Proposal:
        return cls(np.array(d["centres"], dtype=float), np.array(d["sigma"], dtype=float),
                   float(d["defensive"]))


def fit_proposal(points: np.ndarray, defensive: float = DEFENSIVE) -> Proposal:
    """Kernels on (at most MAX_CENTRES of) `points`, worst first, with Scott's width from their
    spread, kept within [SIGMA_MIN, SIGMA_MAX]."""
    if not 0 < defensive <= 1:
        raise ValueError(f"defensive must be in (0, 1] (got {defensive})")
    pts = np.atleast_2d(np.asarray(points, dtype=float))[:MAX_CENTRES]
    k, d = pts.shape
    if k == 0:
        raise ValueError("no points to centre the proposal on")
    spread = pts.std(axis=0, ddof=1) if k > 1 else np.zeros(d)
    sigma = np.clip(spread * k ** (-1.0 / (d + 4)), SIGMA_MIN, SIGMA_MAX)
    return Proposal(pts, sigma, defensive)


@dataclass
class Estimate:
    """The estimate of the failure probability and what it cost."""

    p: float                    # estimated failure probability
    se: float                   # its standard error
    ci_low: float               # 95 % interval
    ci_high: float
    interval: str               # "normal" or "defensive bound" (see the module docstring)
    runs: int                   # runs drawn from the proposal
    failures: int               # of those, failed
    search_runs: int            # runs of the search that placed the proposal
    plain_runs: float | None    # plain sampling's runs for the same standard error
    runs_saved: float | None    # plain_runs - runs - search_runs
    effective_runs: float       # Kish's effective sample size of the failed draws' weights

    def to_dict(self) -> dict:
        return asdict(self)


def estimate(failed: np.ndarray, weights: np.ndarray, defensive: float, search_runs: int = 0) -> Estimate:
    """The importance-sampling estimate of runs that `failed`, with weights p/q."""
    failed = np.asarray(failed, dtype=bool)
    w = np.asarray(weights, dtype=float)
    n = len(failed)
    if n < 2:
        raise ValueError("at least two runs are needed for an estimate")
    x = w * failed
    p = float(x.mean())
    se = float(x.std(ddof=1) / math.sqrt(n))
    k = int(failed.sum())
    if k >= MIN_FAILURES:
        lo, hi, how = max(0.0, p - Z95 * se), min(1.0, p + Z95 * se), "normal"
    else:
        lo, hi, how = 0.0, min(1.0, upper_bound(k, n) / defensive), "defensive bound"
    plain = p * (1 - p) / se ** 2 if se > 0 else None
    wf = w[failed]
    ess = float(wf.sum() ** 2 / (wf ** 2).sum()) if k else 0.0
    return Estimate(p, se, lo, hi, how, n, k, int(search_runs), plain,
                    None if plain is None else plain - n - search_runs, ess)
