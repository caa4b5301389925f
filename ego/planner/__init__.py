"""Convex-QP overtaking planner (lethargy form of Murgovski & Sjöberg, planner.md §2).

Plain numbers and numpy arrays only: nothing here imports SUMO or cosim.
"""
from .config import PlannerConfig
from .planner import OvertakePlanner

__all__ = ["OvertakePlanner", "PlannerConfig"]
