"""Convex-QP overtaking planner (lethargy form of Murgovski & Sjöberg, planner.md §2).

Plain numbers and numpy arrays only: nothing here imports SUMO or cosim.

`OvertakePlanner` is imported on first use (PEP 562): reading a scenario needs only
`PlannerConfig`, and the planner's own imports (scipy.sparse, the QP solvers) are most of
`cosim validate`'s start-up (docs/cosim.md "Batch engine and start-up").
"""
from .config import PlannerConfig

__all__ = ["OvertakePlanner", "PlannerConfig"]


def __getattr__(name: str):
    if name == "OvertakePlanner":
        from .planner import OvertakePlanner
        return OvertakePlanner
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
