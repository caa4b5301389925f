"""Oriented rectangles (vehicle footprints): corners, overlap and distance, in plain floats.

The referee calls `overlap` and `distance` every step for the vehicles close to the ego, so
they are written out without helper calls or temporary lists; the float operations are those of
the textbook form (corner = centre + R(psi) (+-l/2, +-w/2), projections on the four edge
normals, point-to-segment distances), in the same order, so the numbers are the same to the
bit (tests/cosim/test_hot_path.py checks them against that form).
"""
from __future__ import annotations

import math

Rect = tuple[float, float, float, float, float]   # (x centre, y centre, psi, length, width)
Corners = tuple[float, float, float, float, float, float, float, float]   # x0, y0, ..., x3, y3


def corners(x: float, y: float, psi: float, length: float, width: float) -> list[tuple[float, float]]:
    """The four corners, counter-clockwise from front left: centre + R(psi) (+-l/2, +-w/2)."""
    c = _corners(x, y, psi, length, width)
    return [(c[0], c[1]), (c[2], c[3]), (c[4], c[5]), (c[6], c[7])]


def _corners(x: float, y: float, psi: float, length: float, width: float) -> Corners:
    """x + c dx - s dy, y + s dx + c dy for (dx, dy) = (hl, hw), (-hl, hw), (-hl, -hw),
    (hl, -hw): c (-hl) is -(c hl) exactly, so each product is formed once."""
    c, s = math.cos(psi), math.sin(psi)
    hl, hw = 0.5 * length, 0.5 * width
    chl, shw, shl, chw = c * hl, s * hw, s * hl, c * hw
    return (x + chl - shw, y + shl + chw, x - chl - shw, y - shl + chw,
            x - chl + shw, y - shl - chw, x + chl + shw, y + shl - chw)


def _separated(ca: Corners, cb: Corners, ux: float, uy: float) -> bool:
    """The projections of the two corner sets on the axis (ux, uy) do not overlap."""
    a0, a1 = ca[0] * ux + ca[1] * uy, ca[2] * ux + ca[3] * uy
    a2, a3 = ca[4] * ux + ca[5] * uy, ca[6] * ux + ca[7] * uy
    b0, b1 = cb[0] * ux + cb[1] * uy, cb[2] * ux + cb[3] * uy
    b2, b3 = cb[4] * ux + cb[5] * uy, cb[6] * ux + cb[7] * uy
    return (max(a0, a1, a2, a3) <= min(b0, b1, b2, b3)
            or max(b0, b1, b2, b3) <= min(a0, a1, a2, a3))


def _overlap(ca: Corners, cb: Corners, psi_a: float, psi_b: float) -> bool:
    for psi in (psi_a, psi_b):
        c, s = math.cos(psi), math.sin(psi)
        if _separated(ca, cb, c, s) or _separated(ca, cb, -s, c):
            return False
    return True


def overlap(a: Rect, b: Rect) -> bool:
    """Separating-axis test of two oriented rectangles (touching counts as no overlap)."""
    return _overlap(_corners(*a), _corners(*b), a[2], b[2])


def _corners_to_edges(p: Corners, q: Corners, best: float) -> float:
    """The smallest of `best` and the distances of p's corners to q's edges: each corner's
    distance to the nearest point of the edge (its projection clamped to the segment)."""
    hypot = math.hypot
    for i in (0, 2, 4, 6):
        ax, ay = q[i], q[i + 1]
        j = (i + 2) % 8
        dx, dy = q[j] - ax, q[j + 1] - ay
        L2 = dx * dx + dy * dy
        for k in (0, 2, 4, 6):
            px, py = p[k], p[k + 1]
            if L2 == 0:
                u = 0.0
            else:
                u = ((px - ax) * dx + (py - ay) * dy) / L2
                u = u if u < 1.0 else 1.0            # min(1.0, u)
                u = u if u > 0.0 else 0.0            # max(0.0, u)
            d = hypot(px - ax - u * dx, py - ay - u * dy)
            if d < best:
                best = d
    return best


def distance(a: Rect, b: Rect) -> float:
    """Euclidean distance between two oriented rectangles; 0 if they overlap."""
    ca, cb = _corners(*a), _corners(*b)
    if _overlap(ca, cb, a[2], b[2]):
        return 0.0
    return _corners_to_edges(cb, ca, _corners_to_edges(ca, cb, math.inf))
