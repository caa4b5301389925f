"""The configuration trees (ego/settings.py): flat names onto groups, every problem named with
ValueError (also under python -O), and the scenario blocks generated from the same declarations."""
from __future__ import annotations

import subprocess
import sys
from dataclasses import dataclass, field

import pytest

from ego.control_config import ControlConfig
from ego.planner.config import PlannerConfig
from ego.settings import Group, Tree, setting, settings_of


def test_flat_names_map_onto_the_groups():
    cfg = PlannerConfig.from_flat(horizon=30, ax_min=-3, replan_period=None)
    assert (cfg.grid.horizon, cfg.limits.ax_min, cfg.scope.replan_period) == (30, -3, None)
    assert cfg.margins == PlannerConfig().margins
    again = cfg.replace(ax_min=-2)
    assert again.limits.ax_min == -2 and again.grid.horizon == 30 and cfg.limits.ax_min == -3
    assert PlannerConfig.from_flat(**cfg.flat()) == cfg
    assert ControlConfig.from_flat(time_gap=2.0).acc.time_gap == 2.0
    with pytest.raises(TypeError, match="no setting 'horizn'"):
        PlannerConfig.from_flat(horizn=30)


def test_every_problem_of_every_group_is_named():
    with pytest.raises(ValueError) as e:
        PlannerConfig.from_flat(horizon=-1, ax_min=1, max_gaps=0, row_tol=(1.0, 2.0),
                                unseen_oncoming="yes", intervals=20)
    msg = str(e.value)
    for part in ("horizon must be > 0 (got -1)", "ax_min must be < 0 (got 1)",
                 "max_gaps must be >= 1 (got 0)", "row_tol must be a tuple of 5 numbers",
                 "unseen_oncoming must be true or false"):
        assert part in msg, msg
    with pytest.raises(ValueError, match="intervals must be >= fine_intervals"):
        PlannerConfig.from_flat(intervals=20)
    with pytest.raises(ValueError, match="guard_release < guard_engage"):
        ControlConfig.from_flat(guard_release=4.0)
    with pytest.raises(ValueError, match="must be finite"):
        ControlConfig.from_flat(time_gap=float("inf"))


def test_checks_hold_under_python_O():
    code = ("from ego.planner.config import PlannerConfig\n"
            "try:\n    PlannerConfig.from_flat(ax_min=1.0)\nexcept ValueError:\n    print('refused')")
    out = subprocess.run([sys.executable, "-O", "-c", code], capture_output=True, text=True)
    assert out.stdout.strip() == "refused", out.stderr


@dataclass(frozen=True)
class _A(Group):
    x: float = setting(1.0, "m", "x")


@dataclass(frozen=True)
class _B(Group):
    x: float = setting(2.0, "m", "x again")


@dataclass(frozen=True)
class _Both(Tree):
    a: _A = field(default_factory=_A)
    b: _B = field(default_factory=_B)


def test_setting_names_are_unique_across_groups():
    with pytest.raises(TypeError, match="'x' is in groups 'a' and 'b'"):
        settings_of(_Both)


def test_scenario_blocks_are_generated_from_the_trees():
    from cosim.scenario import Control, Planner

    assert set(Planner.model_fields) == set(settings_of(PlannerConfig)) | {"enabled", "planner_class", "options"}
    assert set(Control.model_fields) == set(settings_of(ControlConfig))
    ax_min = Planner.model_fields["ax_min"]
    assert ax_min.default == -4.0 and any(getattr(m, "lt", None) == 0 for m in ax_min.metadata)
