"""A synthetic scenario family with a known failure probability, for the search and estimate
tests: a cheap run function (no SUMO) of the batch tests' base scenario (tests/batch_helpers.py),
importable by worker processes.

The family varies the leader's speed on [10, 20] m/s and the oncoming car's x on [700, 1700] m,
both uniform: in the unit square (a, b) of the two, a run collides inside the disk of radius
R around (0.8, 0.3), so the family's failure probability is pi R^2 = 1e-3 exactly; its min TTC
grows with the distance to that disk's centre.
"""
from __future__ import annotations

import math
from pathlib import Path

from tests.batch_helpers import BASE, fake_summary, write_base, write_batch

P_FAIL = 1e-3
RADIUS = math.sqrt(P_FAIL / math.pi)
CENTRE = (0.8, 0.3)
VARY = {"traffic.lead.speed": {"uniform": [10, 20]}, "traffic.oncoming_car.x": {"uniform": [700, 1700]}}


def unit_point(data: dict) -> tuple[float, float]:
    lead = next(v for v in data["traffic"] if v["id"] == "lead")
    onc = next(v for v in data["traffic"] if v["id"] == "oncoming_car")
    return (float(lead["speed"]) - 10.0) / 10.0, (float(onc["x"]) - 700.0) / 1000.0


def synthetic_run(data: dict, source: str) -> dict:
    a, b = unit_point(data)
    d = math.hypot(a - CENTRE[0], b - CENTRE[1])
    s = fake_summary(data)
    hit = d < RADIUS
    s.update(outcome="collision" if hit else "overtake", collisions=int(hit), overtakes=int(not hit),
             min_ttc_s=round(1.0 + 10.0 * d, 6))
    return s


def write_search(dir: Path, runs: int = 24, seed: int = 3, **extra) -> Path:
    """A search file over the synthetic family (and its base scenario) in `dir`."""
    dir.mkdir(parents=True, exist_ok=True)
    write_base(dir)
    spec = {"scenario": "base.yaml", "runs": runs, "seed": seed, "vary": dict(VARY),
            "objective": {"minimise": "min_ttc_s"}, **extra}
    return write_batch(dir, spec, name="search.yaml")


__all__ = ["BASE", "P_FAIL", "RADIUS", "synthetic_run", "unit_point", "write_search"]
