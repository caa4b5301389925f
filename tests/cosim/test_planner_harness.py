"""Planners of one's own (`planner: {class: ...}`): the loader's refusals (exit 2 naming the
field), the example gap-acceptance planner on its own, and in a real batch against the QP
planner through the same tables (summary, comparison, paired)."""
import math

import numpy as np
import pandas as pd
import pytest
import yaml

from cosim.batch.runner import run_batch
from cosim.cli import main
from cosim.planner_class import TimedPlanner, load_class
from ego.planner_protocol import Planner, PlannerSetup
from ego.types import EgoState, PlanResult, RoadGeometry, TrafficSnapshot
from ego.vehicle import vehicle_params
from tests.conftest import ROOT

EXAMPLE = ROOT / "examples" / "gap_acceptance_seed.yaml"
GAP = "examples.gap_acceptance:GapAcceptancePlanner"


@pytest.fixture(autouse=True)
def at_root(monkeypatch):
    monkeypatch.chdir(ROOT)        # `examples.` is imported from the current directory


@pytest.mark.parametrize("edit, message", [
    ({"class": "examples.gap_acceptance:Nope"}, "planner.class: module 'examples.gap_acceptance' has no 'Nope'"),
    ({"class": "no_such_pkg.mod:X"}, "planner.class: cannot import module 'no_such_pkg.mod'"),
    ({"class": "examples.gap_acceptance"}, "planner.class: must be 'package.module:Class'"),
    ({"class": "examples.gap_acceptance:math"}, "is not a class"),
    ({"class": "collections:OrderedDict"}, "has no plan(t, ego, traffic, previous) method"),
    ({"options": {"pass_gain": 3}}, "planner.options: examples.gap_acceptance:GapAcceptancePlanner"
                                    "(pass_gain): got an unexpected keyword argument 'pass_gain'"),
    ({"class": "qp"}, "planner.options: options are for a planner class of one's own"),
])
def test_bad_planner_class_exits_2_naming_the_field(tmp_path, capsys, edit, message):
    data = yaml.safe_load(EXAMPLE.read_text())
    data["planner"].update(edit)
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(data))
    assert main(["run", str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert f"{f}: " in err and message in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def setup(layout="two_way"):
    return PlannerSetup(RoadGeometry(layout, 5000.0, 3.5, 25.0), vehicle_params("volvo_s60"),
                        22.0, 0.05, 1.0, 1000.0)


def snapshot(*cars):
    """cars: (id, x, y, vx)."""
    return TrafficSnapshot(0.0, tuple(c[0] for c in cars), [c[1] for c in cars],
                           [c[2] for c in cars], [c[3] for c in cars],
                           [0.0 if c[3] >= 0 else math.pi for c in cars],
                           [4.6] * len(cars), [1.8] * len(cars))


def test_example_planner_accepts_a_long_gap_and_refuses_a_short_one():
    cls = load_class(GAP)
    p = cls(setup())
    assert isinstance(p, Planner)
    ego = EgoState(100.0, -1.75, 0.0, 19.44, 0.0, 0.0)
    far = p.plan(0.0, ego, snapshot(("lead", 160.0, -1.75, 15.0), ("onc", 2000.0, 1.75, -20.0)), None)
    assert far.accepted and far.code == ""
    tr = far.trajectory
    assert tr.t[0] == 0.0 and np.all(np.diff(tr.t) > 0)
    assert tr.y[0] == pytest.approx(-1.75) and tr.y[-1] == pytest.approx(-1.75)
    assert tr.y.max() == pytest.approx(1.75)
    # back in the lane with the leader (at constant speed) behind by the return gap
    lead_then = 160.0 + 15.0 * tr.t[-1]
    assert tr.x[-1] - lead_then >= 12.0 + 4.6
    assert tr.vx.max() <= 25.0 + 1e-9
    near = p.plan(0.0, ego, snapshot(("lead", 160.0, -1.75, 15.0), ("onc", 600.0, 1.75, -20.0)), None)
    assert not near.accepted and near.code == "oncoming_ahead"
    assert p.plan(0.0, ego, snapshot(("onc", 600.0, 1.75, -20.0)), None).code == "no_leader"
    assert p.plan(0.0, ego, snapshot(("lead", 160.0, -1.75, 15.0)), tr).status == "skipped"
    one_way = cls(setup("one_way"))
    beside = snapshot(("lead", 160.0, -1.75, 15.0), ("adj", 110.0, 1.75, 20.0))
    assert one_way.plan(0.0, ego, beside, None).code == "adjacent_blocked"


def test_the_harness_times_each_call_and_checks_the_result():
    class Slow:
        def plan(self, t, ego, traffic, previous):
            import time
            time.sleep(0.02)
            return PlanResult(t, "infeasible", False, solve_ms=999.0, iterations=0, code="no_leader")

    res = TimedPlanner(Slow()).plan(0.0, EgoState(0, 0, 0, 0, 0, 0), snapshot(), None)
    assert 20.0 <= res.solve_ms < 500.0          # the harness's clock, not the planner's claim

    class Wrong:
        def plan(self, t, ego, traffic, previous):
            return {"accepted": True}

    with pytest.raises(TypeError, match="not an ego.types.PlanResult"):
        TimedPlanner(Wrong()).plan(0.0, EgoState(0, 0, 0, 0, 0, 0), snapshot(), None)


def test_example_planner_in_a_batch_against_the_qp_planner(tmp_path):
    """The bundled example batch, cut to 3 points: both planners on the same draws, through
    the same summary, comparison and paired tables."""
    data = yaml.safe_load((ROOT / "examples" / "batch_gap_acceptance.yaml").read_text())
    data.update(runs=3, scenario=str(ROOT / "scenarios" / "seed_oncoming_car.yaml"))
    f = tmp_path / "batch.yaml"
    f.write_text(yaml.safe_dump(data))
    res = run_batch(f, tmp_path / "out", workers=2, progress=False)
    t = res.table
    assert len(t) == 6 and (t["error"] == "").all(), t["error"].tolist()
    assert list(t["planner.class"]) == ["qp", GAP] * 3
    assert (t["seed"].to_numpy()[::2] == t["seed"].to_numpy()[1::2]).all()
    gap, qp = t[t["planner.class"] == GAP], t[t["planner.class"] == "qp"]
    assert (gap["plans"] > 0).all() and (gap["collisions"] == 0).all()
    assert gap["outcome"].isin(["overtake", "no_overtake"]).all()
    # the example decides in microseconds, the QP planner in milliseconds: both timed by us
    assert gap["plan_ms_median"].max() < qp["plan_ms_median"].min()
    comparison = pd.read_csv(tmp_path / "out" / "comparison.csv")
    assert {"success_rate[qp]", f"success_rate[{GAP}]"} <= set(comparison.columns)
    paired = pd.read_csv(tmp_path / "out" / "paired.csv")
    assert paired.loc[0, "reference"] == "qp" and paired.loc[0, "compared"] == GAP
    assert paired.loc[0, "pairs"] == 3
