"""SUMO's own driver as the baseline, and planner-vs-SUMO comparison tables."""
import math

import pandas as pd
import yaml

from cosim.batch.runner import run_batch
from cosim.batch.tables import side_by_side, summarise
from cosim.runner import run_scenario
from cosim.scenario import load_scenario
from tests.conftest import SCENARIOS


def test_sumo_driver_overtakes_through_the_opposite_lane_with_the_same_referee(tmp_path):
    s = run_scenario(load_scenario(SCENARIOS / "seed_multiple_reoptimisation.yaml"), tmp_path, driver="sumo")
    assert s["driver"] == "sumo" and s["plans"] == 0 and s["max_abs_steer_rad"] is None
    assert s["outcome"] == "overtake" and s["overtakes"] == 1 and s["collisions"] == 0
    tr = pd.read_csv(tmp_path / "trace.csv")
    # SUMO's lane change is continuous (3 s), so the referee sees the ego cross the centre line
    crossing = tr[(tr.y > -1.0) & (tr.y < 1.0)]
    assert len(crossing) > 10
    assert s["time_in_left_lane_s"] > 3.0 and "overtake" in set(tr["mode"])
    assert tr.vx.max() <= 22.0 + 1e-6          # SUMO keeps the ego's desired (set) speed


def test_side_by_side_pivots_each_driver_into_its_own_columns():
    rows = []
    for drv, x in [("planner", 1), ("planner", 2), ("sumo", 1), ("sumo", 2)]:
        rows.append({"run": len(rows), "ego.driver": drv, "x": x,
                     "outcome": "overtake" if drv == "planner" else "no_overtake",
                     "collisions": 0, "time_in_left_lane_s": 8.0 if drv == "planner" else 0.0,
                     "min_ttc_s": 3.0, "overtake_duration_s": 9.0 if drv == "planner" else math.nan})
    df = pd.DataFrame(rows * 3)
    summary = summarise(df, ["ego.driver", "x"])
    cmp = side_by_side(summary)
    assert list(cmp["x"]) == [1, 2]
    assert (cmp["success_rate[planner]"] == 1.0).all() and (cmp["success_rate[sumo]"] == 0.0).all()
    assert (cmp["runs[planner]"] == 3).all()
    assert (cmp["mean_time_in_left_lane_s[planner]"] == 8.0).all()
    assert side_by_side(summarise(df[df["ego.driver"] == "sumo"], ["ego.driver"])) is None


def test_side_by_side_keeps_the_group_with_no_value():
    # grouped by the driver and a column with empty cells (collision_kind of the runs without
    # a collision): the empty group is a row of the comparison too, not dropped
    rows = []
    for drv, kind in [("planner", "head_on"), ("planner", None), ("sumo", None), ("sumo", None)]:
        rows.append({"run": len(rows), "ego.driver": drv, "collision_kind": kind,
                     "outcome": "collision" if kind else "overtake", "collisions": int(bool(kind))})
    cmp = side_by_side(summarise(pd.DataFrame(rows), ["ego.driver", "collision_kind"]))
    assert len(cmp) == 2
    empty = cmp[cmp["collision_kind"].isna()].iloc[0]
    assert empty["runs[planner]"] == 1 and empty["runs[sumo]"] == 2
    assert empty["success_rate[sumo]"] == 1.0


def test_comparison_batch_writes_side_by_side_tables(tmp_path):
    batch = {
        "scenario": str(SCENARIOS / "seed_oncoming_car.yaml"),
        "runs": 4, "seed": 3, "sampling": "grid",
        "vary": {"ego.driver": {"choice": ["planner", "sumo"]},
                 "traffic.oncoming_car.x": {"choice": [900, 2400]}},
        "group_by": ["ego.driver", "traffic.oncoming_car.x"],
    }
    f = tmp_path / "cmp.yaml"
    f.write_text(yaml.safe_dump(batch))
    run_batch(f, tmp_path / "out", workers=1)
    runs = pd.read_csv(tmp_path / "out" / "runs.csv")
    assert sorted(runs["driver"]) == ["planner", "planner", "sumo", "sumo"]
    assert (runs["ego.driver"] == runs["driver"]).all()
    cmp = pd.read_csv(tmp_path / "out" / "comparison.csv")
    assert len(cmp) == 2 and {"success_rate[planner]", "success_rate[sumo]",
                              "collision_rate[planner]", "min_ttc_s_p05[sumo]"} <= set(cmp.columns)
    assert (cmp["collision_rate[planner]"] == 0).all()
    assert "success_rate[planner]" in (tmp_path / "out" / "comparison.md").read_text()
