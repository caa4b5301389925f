"""Oriented rectangles (vehicle footprints): corners, overlap and distance, in plain floats."""
from __future__ import annotations

import math

Rect = tuple[float, float, float, float, float]   # (x centre, y centre, psi, length, width)


def corners(x: float, y: float, psi: float, length: float, width: float) -> list[tuple[float, float]]:
    c, s = math.cos(psi), math.sin(psi)
    hl, hw = 0.5 * length, 0.5 * width
    return [(x + c * dx - s * dy, y + s * dx + c * dy)
            for dx, dy in ((hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw))]


def _axes(psi: float) -> tuple[tuple[float, float], tuple[float, float]]:
    c, s = math.cos(psi), math.sin(psi)
    return (c, s), (-s, c)


def overlap(a: Rect, b: Rect) -> bool:
    """Separating-axis test of two oriented rectangles (touching counts as no overlap)."""
    ca, cb = corners(*a), corners(*b)
    for axis in (*_axes(a[2]), *_axes(b[2])):
        pa = [px * axis[0] + py * axis[1] for px, py in ca]
        pb = [px * axis[0] + py * axis[1] for px, py in cb]
        if max(pa) <= min(pb) or max(pb) <= min(pa):
            return False
    return True


def _point_segment(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    dx, dy = bx - ax, by - ay
    L2 = dx * dx + dy * dy
    u = 0.0 if L2 == 0 else max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / L2))
    return math.hypot(px - ax - u * dx, py - ay - u * dy)


def distance(a: Rect, b: Rect) -> float:
    """Euclidean distance between two oriented rectangles; 0 if they overlap."""
    if overlap(a, b):
        return 0.0
    ca, cb = corners(*a), corners(*b)
    best = math.inf
    for P, Q in ((ca, cb), (cb, ca)):
        for px, py in P:
            for i in range(4):
                ax, ay = Q[i]
                bx, by = Q[(i + 1) % 4]
                d = _point_segment(px, py, ax, ay, bx, by)
                if d < best:
                    best = d
    return best
