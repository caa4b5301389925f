"""Difference operators and Hessian bands on a non-uniform s-grid (docs/planner.md "The QP"),
and the grid terms the QP rows, the cost and the node values share.

Everything here depends on the grid alone. A planner call assembles the QP of a grid one to
several times (relinearisation and repair passes, candidate orders of one platoon) and
extracts the nodes of each solution on it: `grid_terms(s)` computes the terms once per grid,
with the same operations as where they are used, so that every figure is the same as when
they were recomputed at each use.
"""
from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np


def lateral_operators(h: np.ndarray):
    """Coefficients of p'(s) at the inner nodes and of p''(s) on the inner intervals, as
    banded rows on Y: a_k = sum_j A[k, j] Y_{k+j} (j = 0..2) is dp/ds at node k+1, and
    j_k = sum_j J[k, j] Y_{k+j} (j = 0..3) is d2p/ds2 between nodes k+1 and k+2."""
    h0, h1 = h[:-1], h[1:]
    hm = 0.5 * (h0 + h1)
    A = np.stack([1.0 / (h0 * hm), -(1.0 / h0 + 1.0 / h1) / hm, 1.0 / (h1 * hm)], 1)
    inv = 1.0 / h[1:-1]
    J = np.stack([-A[:-1, 0], A[1:, 0] - A[:-1, 1], A[1:, 1] - A[:-1, 2], A[1:, 2]], 1) * inv[:, None]
    return A, J


def banded_hessian(w0, h, w1, w2, terms: GridTerms | None = None):
    """Upper diagonals (0, +1, +2) of the Hessian of
        sum_k w0_k x_k^2 + sum_k w1_k ((x_{k+1} - x_k)/h_k)^2 + sum_k w2_k (a_k)^2
    with a_k the second-derivative operator of lateral_operators (on x instead of Y).
    The weights may carry leading axes (several Hessians on one grid at once, elementwise the
    same arithmetic); `terms`: the grid's terms if at hand."""
    w0 = np.asarray(w0, float)
    N = w0.shape[-1]
    if terms is None:
        A, _ = lateral_operators(h)
        A2, h2 = A ** 2, h ** 2
        Ac, A2c = (A[:, 0], A[:, 1], A[:, 2]), (A2[:, 0], A2[:, 1], A2[:, 2])
    else:
        Ac, A2c, h2 = terms.Ac, terms.A2c, terms.h2
    d0 = w0.copy()
    g = w1 / h2
    d0[..., :-1] += g
    d0[..., 1:] += g
    d1 = -g
    d2 = np.zeros(w0.shape[:-1] + (N - 2,))
    for i in range(3):
        d0[..., i:N - 2 + i] += w2 * A2c[i]
    for i, j in ((0, 1), (1, 2)):
        d1[..., i:N - 2 + i] += w2 * Ac[i] * Ac[j]
    d2 += w2 * Ac[0] * Ac[2]
    return np.concatenate([d0, d1, d2], axis=-1)


@dataclass(frozen=True, slots=True)
class GridTerms:
    """Terms of one grid s (m): h_k = s_{k+1} - s_k and what is made of it alone."""

    s: np.ndarray
    h: np.ndarray        # m, intervals
    inv: np.ndarray      # 1/h
    half: np.ndarray     # h/2 (trapezoid)
    h2: np.ndarray       # h^2
    hsum: np.ndarray     # h_{k-1} + h_k at the inner nodes
    hm: np.ndarray       # (h_{k-1} + h_k)/2
    wn: np.ndarray       # trapezoid node weights: sum of the halves of the intervals around
    Ac: tuple            # the three columns of lateral_operators' A (contiguous)
    A2c: tuple           # their squares (the Hessian's diagonal terms)
    J: np.ndarray        # lateral_operators' J


def _terms(s: np.ndarray) -> GridTerms:
    """The terms, each with lateral_operators' own operations (1/h_{k-1}, 1/h_k and the inner
    1/h_k taken from 1/h, the same quotients)."""
    h = s[1:] - s[:-1]
    inv = 1.0 / h
    half = 0.5 * h
    wn = np.zeros(len(s))
    wn[:-1] += half
    wn[1:] += half
    h0, h1 = h[:-1], h[1:]
    hsum = h0 + h1
    hm = 0.5 * hsum
    a0, a1, a2 = 1.0 / (h0 * hm), -(inv[:-1] + inv[1:]) / hm, 1.0 / (h1 * hm)
    J = np.empty((len(h) - 2, 4))                # the columns in place of a stack, then scaled
    np.negative(a0[:-1], out=J[:, 0])
    np.subtract(a0[1:], a1[:-1], out=J[:, 1])
    np.subtract(a1[1:], a2[:-1], out=J[:, 2])
    J[:, 3] = a2[1:]
    J *= inv[1:-1, None]
    gt = GridTerms(s, h, inv, half, h ** 2, hsum, hm, wn, (a0, a1, a2),
                   (a0 ** 2, a1 ** 2, a2 ** 2), J)
    for a in (s, h, inv, half, gt.h2, hsum, hm, wn, J) + gt.Ac + gt.A2c:
        a.flags.writeable = False          # shared by every user of the grid
    return gt


_CACHE: OrderedDict[bytes, GridTerms] = OrderedDict()
_CACHE_SIZE = 8


def grid_terms(s: np.ndarray) -> GridTerms:
    """The terms of grid s, from a small cache keyed by the grid's values (the last few grids
    of the process: those of the call being planned)."""
    s = np.asarray(s, float)
    key = s.tobytes()
    gt = _CACHE.get(key)
    if gt is None:
        gt = _terms(s.copy())
        _CACHE[key] = gt
        if len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
    return gt
