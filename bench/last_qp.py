"""The QP of the planner's last solver call, for the benchmarks that re-solve it bare (OSQP
alone, or another back-end) against what the planner's call cost."""
from __future__ import annotations

from ego.planner import solve as solve_stage


class LastQP:
    """Wraps SolveStrategy._call once per process; ``last`` is (QP key, QPData, linearisation
    point) of the latest call, None before the first."""

    def __init__(self) -> None:
        self.last = None
        orig = solve_stage.SolveStrategy._call
        rec = self

        def call(strategy, qp, d, zbar, x0, budget, backend=None, precise=False):
            rec.last = (qp.key, d, zbar.copy())
            return orig(strategy, qp, d, zbar, x0, budget, backend, precise)

        solve_stage.SolveStrategy._call = call
