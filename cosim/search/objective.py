"""What the optimiser minimises and how runs rank (docs/formats.md "Search file").

- A run's value is its summary key `objective.minimise` (e.g. min_ttc_s) or
  `objective.maximise` (e.g. max_abs_lat_accel_mps2). `sign` is +1 for the one, -1 for the
  other: the optimiser always minimises sign * value, and "worse" means a lower sign * value.
- A collision ranks worst: the optimiser is told its value less COLLISION_OFFSET (0 less it
  when the run has no value), below any run without a collision; samplers rank values (TPE
  splits them at a quantile, CMA-ES weighs them by rank), so the offset only orders them.
- A run without a value is told `objective.missing`, or, without one, told as failed: the
  sampler learns nothing from it. A run with outcome `error` is told as failed and never ranks.
- Ranking (worst first): collisions (by value, 0 for one without), then the other runs by
  value, then those without a value; ties by run.
"""
from __future__ import annotations

import math
from typing import Any

FAILURE = "collision"          # the outcome that ranks worst
COLLISION_OFFSET = 1.0e6


def value_of(row: dict, key: str) -> float | None:
    """The run's objective value (None if missing or not a finite number)."""
    v = row.get(key)
    if v is None or isinstance(v, bool):
        return None
    try:
        v = float(v)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def is_failure(row: dict) -> bool:
    return row.get("outcome") == FAILURE


def told_value(row: dict, key: str, missing: float | None, sign: float = 1.0) -> float | None:
    """What the optimiser (minimising) is told for the run of `row` (None: told as failed);
    `missing` is a value of the key, as the search file gives it."""
    if row.get("outcome") in (None, "error"):
        return None
    v = value_of(row, key)
    if is_failure(row):
        return (sign * v if v is not None else 0.0) - COLLISION_OFFSET
    if v is None:
        return None if missing is None else sign * missing
    return sign * v


def rank_key(row: dict, key: str, sign: float = 1.0) -> tuple[int, float, int]:
    """Sort key, worst first: collisions (a missing value as 0, as told), then sign * value,
    then no value; ties by run."""
    v = value_of(row, key)
    if is_failure(row):
        return (0, 0.0 if v is None else sign * v, int(row["run"]))
    return (1, math.inf if v is None else sign * v, int(row["run"]))


def ranked(rows: list[dict], key: str, sign: float = 1.0) -> list[dict]:
    """The rows that rank (every outcome but `error`), worst first."""
    return sorted((r for r in rows if r.get("outcome") not in (None, "error")),
                  key=lambda r: rank_key(r, key, sign))


def describe(row: dict[str, Any], key: str) -> str:
    v = value_of(row, key)
    return f"{key} = {'null' if v is None else repr(v)}, outcome {row.get('outcome')}"
