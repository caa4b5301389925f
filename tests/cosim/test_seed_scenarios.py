"""The report's desktop simulations (§5) in closed loop with SUMO, and the planner's fallbacks
against an oncoming car."""

import pandas as pd
import pytest

from cosim.runner import run_scenario
from cosim.scenario import load_scenario, parse_scenario
from tests.conftest import SCENARIOS


def run_file(name, tmp_path):
    s = run_scenario(load_scenario(SCENARIOS / name), tmp_path)
    return s, pd.read_csv(tmp_path / "trace.csv"), pd.read_csv(tmp_path / "plans.csv")


@pytest.mark.parametrize("name", ["seed_single_reoptimisation.yaml", "seed_multiple_reoptimisation.yaml"])
def test_seed_single_leader_overtake_report_magnitudes(name, tmp_path):
    s, tr, plans = run_file(name, tmp_path)
    assert s["outcome"] == "overtake" and s["overtakes"] == 1
    assert s["collisions"] == 0 and s["sumo_collisions"] == 0
    # report Figs. 18-19 and 23-24: steering of the order of 1e-2 rad, acceleration well under 1
    assert s["max_abs_steer_rad"] <= 0.01
    assert s["max_abs_accel_mps2"] < 1.0
    assert s["rms_tracking_error_m"] <= 0.10 and s["max_tracking_error_m"] <= 0.30
    assert set(tr["mode"]) >= {"overtake"}
    # it really went into the left lane and came back to its lane centre
    assert tr.y.max() > 0.5 and abs(tr.y.iloc[-1] + 1.75) < 0.05
    expected_plans = 1 if "single" in name else 20
    assert len(plans) >= expected_plans and plans.accepted.iloc[0]


def test_seed_infinite_time_overtakes_both_leaders(tmp_path):
    s, tr, plans = run_file("seed_infinite_time.yaml", tmp_path)
    assert s["outcome"] == "overtake" and s["overtakes"] == 2
    assert s["collisions"] == 0 and s["sumo_collisions"] == 0
    assert s["rms_tracking_error_m"] <= 0.10 and s["max_tracking_error_m"] <= 0.30
    # the second leader lies beyond the first horizon: it is overtaken only later, after replans
    assert s["first_overtake_t_s"] < 35.0 and len(plans) == 36


def oncoming_case(onc_x):
    return parse_scenario({
        "name": "oncoming-case",
        "road": {"layout": "two_way", "length": 4000, "lane_width": 3.5, "speed_limit": 25.0},
        "simulation": {"duration": 50, "step": 0.05, "seed": 1},
        "ego": {"x": 100, "speed": 19.44, "set_speed": 22.0},
        "traffic": [{"id": "lead", "lane": "ego", "x": 160, "speed": 15.0},
                    {"id": "onc", "lane": "left", "x": onc_x, "speed": 20.0}],
    }, "<test>")


def test_oncoming_car_too_close_means_wait_then_overtake_after_it_passes(tmp_path):
    # 350 m ahead (planner.md §4.1: no room for a pass before it); the ego waits in ACC
    s = run_scenario(oncoming_case(450.0), tmp_path)
    assert s["collisions"] == 0 and s["sumo_collisions"] == 0
    tr = pd.read_csv(tmp_path / "trace.csv")
    traffic = pd.read_csv(tmp_path / "traffic.csv")
    onc = traffic[traffic.id == "onc"].set_index("t").x
    meet = float((onc - tr.set_index("t").x).abs().idxmin())        # when they pass each other
    left = tr[tr.y + 0.5 * 1.87 > 0.0]
    assert len(left) and left.t.min() > meet - 0.5                     # not in its lane before
    assert s["outcome"] == "overtake"


def test_oncoming_car_far_enough_lets_the_ego_go_first(tmp_path):
    s = run_scenario(oncoming_case(1500.0), tmp_path)
    assert s["outcome"] == "overtake" and s["collisions"] == 0
    assert s["min_ttc_s"] is None or s["min_ttc_s"] > 2.0


def test_planner_runs_are_bit_for_bit_reproducible(tmp_path):
    # the planner in the loop, an oncoming car and an oncoming SUMO stream
    data = {
        "name": "determinism",
        "road": {"layout": "two_way", "length": 4000, "lane_width": 3.5, "speed_limit": 25.0},
        "simulation": {"duration": 30, "step": 0.05, "seed": 5},
        "ego": {"x": 100, "speed": 19.44, "set_speed": 22.0},
        "traffic": [{"id": "lead", "lane": "ego", "x": 160, "speed": 15.0},
                    {"id": "onc", "lane": "left", "x": 1400, "speed": 20.0}],
        "flows": [{"id": "stream", "lane": "left", "rate": 120, "speed": {"mean": 21, "std": 1.5},
                   "begin": 10}],
    }
    for name in ("a", "b"):
        (tmp_path / name).mkdir()
        run_scenario(parse_scenario(data, "<test>"), tmp_path / name)
    for f in ("trace.csv", "traffic.csv"):
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes(), f
    pa, pb = (pd.read_csv(tmp_path / n / "plans.csv").drop(columns="solve_ms") for n in "ab")
    pd.testing.assert_frame_equal(pa, pb)
    assert pa.accepted.any()
