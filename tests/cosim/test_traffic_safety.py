"""The planner in the traffic a study meets, closed loop with SUMO: leaders braking hard during
the approach and during the pass (with and without oncoming traffic), oncoming Poisson streams
at 250 and 400 veh/h, a 16.5 m truck. In every one: no collision (our referee and SUMO's own),
min TTC >= 1 s, lateral acceleration <= 3 m/s^2, never above the speed limit, cut-in time gap
>= 1 s, return margin >= 1.5 s; and the ego overtakes. And a leader that speeds up during the
pass, which the ego leaves with a margin. And a short sensor range, within which the ego's
sight ends."""
import pytest

from cosim.runner import make_planner, run_scenario
from cosim.scenario import load_scenario, parse_scenario
from ego.vehicle import vehicle_params
from tests.conftest import SCENARIOS, make_scenario

CASES = ["brake_approach", "brake_approach_oncoming", "brake_during_pass",
         "brake_during_pass_oncoming", "oncoming_stream_250", "oncoming_stream_400",
         "truck_leader"]


@pytest.fixture(scope="module")
def summaries():
    return {name: run_scenario(load_scenario(SCENARIOS / f"{name}.yaml")) for name in CASES}


@pytest.mark.parametrize("name", CASES)
def test_safe_and_overtakes(summaries, name):
    s = summaries[name]
    assert s["outcome"] == "overtake", (s["outcome"], s.get("no_overtake_reason"), s.get("error"))
    assert s["collisions"] == 0 and s["sumo_collisions"] == 0
    assert s["min_ttc_s"] is None or s["min_ttc_s"] >= 1.0
    assert s["max_abs_lat_accel_mps2"] <= 3.0
    assert s["max_speed_mps"] <= 25.0
    assert s["min_cut_in_time_gap_s"] is None or s["min_cut_in_time_gap_s"] >= 1.0
    assert s["min_return_margin_s"] is None or s["min_return_margin_s"] >= 1.5
    assert s["max_time_in_left_lane_s"] <= 15.0 + 0.05
    assert s["plan_ms_p99"] is not None


def test_braking_leaders_trigger_replans_beside_the_period(summaries):
    for name in ("brake_approach", "brake_approach_oncoming", "brake_during_pass"):
        assert summaries[name]["event_replans"] >= 1, name


def test_oncoming_streams_meet_oncoming_traffic_after_the_return(summaries):
    for name in ("oncoming_stream_250", "oncoming_stream_400", "brake_approach_oncoming"):
        assert summaries[name]["min_return_margin_s"] is not None, name


def test_a_leader_that_speeds_up_during_the_pass_is_left_with_a_margin():
    # it speeds up as the ego draws level: the pass no longer fits before the oncoming cars,
    # and the ego comes back in behind it keeping the planner's m_lon (5 m), safely
    s = run_scenario(load_scenario(SCENARIOS / "leader_speeds_up.yaml"))
    assert s["outcome"] == "aborted" and s["collisions"] == 0 and s["sumo_collisions"] == 0
    assert s["min_headway_m"] >= 5.0
    assert s["min_ttc_s"] is None or s["min_ttc_s"] >= 1.0
    assert s["min_return_margin_s"] is None or s["min_return_margin_s"] >= 1.5
    assert s["max_time_in_left_lane_s"] <= 15.0 + 0.05


def test_summary_times_are_rounded_like_the_other_keys(summaries):
    # t = k * step carries float noise (14.600000000000001 for step 281 of 0.05 s); the
    # summary keeps 6 decimals, as for every other key
    for name in CASES:
        t = summaries[name]["first_overtake_t_s"]
        assert t is not None and round(t, 6) == t, (name, t)


def _short_sight(sensor_range: float) -> dict:
    """The seed case (leader 60 m ahead at 15 m/s) with one oncoming car 600 m ahead at the
    speed limit, and the given sensor range."""
    return make_scenario(
        road={"layout": "two_way", "length": 3000, "lane_width": 3.5, "speed_limit": 25.0},
        simulation={"duration": 30, "step": 0.05, "seed": 1},
        ego={"x": 100, "speed": 19.44, "set_speed": 22.0, "sensor_range": sensor_range},
        planner={},
        traffic=[{"id": "lead", "lane": "ego", "x": 160, "speed": 15.0, "driver": "constant"},
                 {"id": "onc", "lane": "left", "x": 700, "speed": 25.0, "driver": "constant"}])


def test_the_planner_sees_no_farther_than_the_sensor_range():
    """Found with a 250 m sensor range: the planner kept its 1000 m detection range, took the
    road beyond the sensors for empty, started passes an oncoming car then cut short (13 aborts
    and a collision in 80 runs of an oncoming stream). With 300 m of sight the ego now stays in
    its lane (a pass at these speeds needs about 600 m); with 1000 m it lets the car pass,
    then overtakes."""
    s = parse_scenario(_short_sight(300.0), "short_sight")
    _, cfg = make_planner(s, vehicle_params(s.ego.vehicle))
    assert cfg.scope.detection_range == 300.0
    short = run_scenario(s)
    assert short["time_in_left_lane_s"] == 0.0 and short["outcome"] == "no_overtake"
    assert short["no_overtake_reason"] == "oncoming_ahead"
    far = run_scenario(parse_scenario(_short_sight(1000.0), "short_sight"))
    assert far["outcome"] == "overtake" and far["collisions"] == 0
    assert far["min_return_margin_s"] is None      # the oncoming car had passed before
