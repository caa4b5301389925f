"""Reason codes of planner calls that give no new overtaking plan (docs/planner.md "Reason codes").

A call's `code` is the first of these that applies: a condition of the whole call (no leader,
no speed advantage, ...) or, when candidate orders were tried, why the first one (overtake now,
ahead of every oncoming car seen) was rejected. The summary's `no_overtake_reason` is the most
frequent code of a run's calls that gave no plan.
"""
from __future__ import annotations

CODES = {
    # the whole call
    "no_leader": "no vehicle ahead in the ego lane to overtake",
    "small_advantage": "the set speed is less than min_speed_advantage above the leader's speed",
    "speed_limit": "the speed limit (v_max) leaves no speed advantage over the leader",
    "slow_ego": "the ego is not yet faster than the leader (it is catching up or braking)",
    "error": "the planner failed (a solver error or an unexpected exception)",
    # one candidate order
    "oncoming_ahead": "an oncoming car the ego would pass before leaves too little time",
    "oncoming_passing": "waiting for an oncoming car to pass leaves no room before the leader",
    "adjacent_blocked": "a car in the left lane leaves no gap",
    "next_leader": "no room to return in front of the leader before the next one",
    "occupancy": "the pass would take longer than max_time_in_left",
    "current_position": "the ego's present position already violates the order",
    "qp_infeasible": "the QP has no solution (no plan within every limit)",
    "budget": "the solver's iteration budget of the call was spent",
    "limits": "the solution breaks a kinematic limit beyond the tolerance",
    "unsafe": "the plan fails the verification against the predicted traffic",
    "beyond_max_gaps": "more candidate gaps than max_gaps / max_candidates",
}


def describe(code: str) -> str:
    return CODES.get(code, code)
