"""Faults inside a run end it with a defined outcome, never an exception or a hang."""
import math

import pytest

from cosim import loop as loop_mod
from cosim import planner_agent
from cosim.runner import run_scenario
from cosim.scenario import parse_scenario
from ego.types import EgoState
from tests.conftest import make_scenario


def scn(**blocks):
    return parse_scenario(make_scenario(**blocks), "test.yaml")


def test_nan_in_the_ego_state_ends_the_run_with_error(monkeypatch, tmp_path):
    real = planner_agent.bicycle.step

    def poisoned(state, accel, steer, dt, p):
        new = real(state, accel, steer, dt, p)
        return EgoState(new.x, math.nan, new.psi, new.vx, new.vy, new.yaw_rate) if new.x > 150 else new

    monkeypatch.setattr(planner_agent.bicycle, "step", poisoned)
    s = run_scenario(scn(), tmp_path)
    assert s["outcome"] == "error" and "non-finite ego state" in s["error"]
    assert 2.0 < s["sim_time_s"] < 3.0
    assert (tmp_path / "summary.json").exists() and (tmp_path / "trace.csv").exists()


def test_ego_reaching_the_end_of_the_road_stops_the_run(tmp_path):
    s = run_scenario(scn(road={"layout": "two_way", "length": 600, "lane_width": 3.5, "speed_limit": 25},
                         simulation={"duration": 40, "step": 0.05, "seed": 1}), tmp_path)
    assert s["end_reason"] == "road_end" and s["outcome"] == "no_overtake"
    # x + L/2 reaches 599 m from x = 100 at 20 m/s: about 24.8 s
    assert s["sim_time_s"] == pytest.approx((599 - 100 - 4.63 / 2) / 20.0, abs=0.1)


def test_scripted_vehicle_leaving_the_network_does_not_break_the_run(tmp_path):
    # the car runs off the end of the road (SUMO removes it) before its speed change is due
    s = run_scenario(scn(road={"layout": "two_way", "length": 2000, "lane_width": 3.5, "speed_limit": 25},
                         ego={"x": 100, "speed": 10.0, "set_speed": 10.0},
                         traffic=[{"id": "fast", "lane": "ego", "x": 1900, "speed": 25.0,
                                   "speed_changes": [{"at": 10, "speed": 5, "accel": 2}]}]), tmp_path)
    assert s["outcome"] == "no_overtake" and s["error"] == "" and s["sim_time_s"] == 20.0


def test_an_exception_inside_the_run_becomes_an_error_summary(monkeypatch, tmp_path):
    def boom(*a, **k):
        raise RuntimeError("SUMO went away")

    monkeypatch.setattr(loop_mod.ClosedLoop, "run", boom)
    s = run_scenario(scn(), tmp_path)
    assert s["outcome"] == "error" and "SUMO went away" in s["error"]
    assert (tmp_path / "summary.json").exists()


def test_ego_pushed_off_the_road_and_the_network_ends_the_run_off_road(monkeypatch, tmp_path):
    real = planner_agent.bicycle.step

    def sideways(state, accel, steer, dt, p):
        new = real(state, accel, steer, dt, p)
        if new.x > 150:   # a lateral jump of 0.5 m per step towards the left, off the network
            return EgoState(new.x, new.y + 0.5, new.psi, new.vx, new.vy, new.yaw_rate)
        return new

    monkeypatch.setattr(planner_agent.bicycle, "step", sideways)
    s = run_scenario(scn(), tmp_path)
    assert s["outcome"] == "off_road" and s["end_reason"] in ("off_road", "error")
    assert s["sim_time_s"] < 5.0          # decided at about 2.7 s, stopped 1 s later at most


def test_flow_inserting_on_top_of_the_ego_is_held_back_by_sumo(tmp_path):
    # the ego sits at the very start of the road where an ego-lane flow enters
    s = run_scenario(scn(ego={"x": 3.0, "speed": 5.0, "set_speed": 5.0},
                         flows=[{"id": "behind", "lane": "ego", "rate": 3600, "speed": 20.0,
                                 "driver": "sumo", "prefill": False, "lane_changes": False}]), tmp_path)
    # SUMO delays each insertion until the entry is clear: no vehicle appears inside the ego
    assert s["error"] == "" and s["outcome"] == "no_overtake"
    assert s["collisions"] == 0 and s["sumo_collisions"] == 0 and s["min_gap_m"] > 1.0
