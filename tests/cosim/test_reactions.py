"""SUMO drivers that react to the ego (cosim/reaction.py, docs/cosim.md "Reactions to the ego"),
in real SUMO: a wrong-way ego (ego.lane: left, no planner) standing or driving in the oncoming
lane, met by a SUMO car that reacts to it and by one that does not (reacts_to_ego: false)."""
import math

import numpy as np
import pandas as pd
import pytest

from cosim.reaction import krauss_safe_speed, oncoming_decel
from cosim.runner import run_scenario
from cosim.scenario import parse_scenario
from cosim.vtypes import driver_limits
from tests.conftest import make_scenario

EGO_HALF = 4.63 / 2      # m, the volvo_s60 preset


def wrong_way(tmp_path, name, ego_speed, ego_x, reacts):
    car = {"id": "oncoming", "lane": "left", "x": 1300, "speed": 20.0, "driver": "sumo",
           "lane_changes": False}
    if reacts is not None:
        car["reacts_to_ego"] = reacts
    scn = parse_scenario(make_scenario(
        road={"layout": "two_way", "length": 3000, "lane_width": 3.5, "speed_limit": 25.0},
        simulation={"duration": 30, "step": 0.05, "seed": 1},
        ego={"x": ego_x, "speed": ego_speed, "set_speed": ego_speed, "lane": "left"},
        traffic=[car]), "test.yaml")
    out = tmp_path / name
    out.mkdir()
    s = run_scenario(scn, out)
    tr = pd.read_csv(out / "trace.csv").set_index("t")
    tf = pd.read_csv(out / "traffic.csv")
    car = tf[tf.id == "oncoming"].set_index("t")
    half = scn.traffic[0].length / 2
    t = car.index.intersection(tr.index)
    gap = (car.loc[t, "x"] - half) - (tr.loc[t, "x"] + EGO_HALF)   # bumper to bumper, m
    return s, tr, car.loc[t], gap


def braking_onset(car):
    """The first time the car is below 19.9 m/s (it starts at 20)."""
    slow = car[car.speed < 19.9]
    return slow.index[0] if len(slow) else math.inf


def test_a_reacting_car_stops_short_of_a_wrong_way_ego_standing_in_its_lane(tmp_path):
    s, tr, car, gap = wrong_way(tmp_path, "react", 0.0, 800, None)    # default: reacts
    assert s["collisions"] == 0 and s["sumo_collisions"] == 0
    assert s["ego_reactions"] == 1
    assert np.allclose(tr.x, 800.0) and np.allclose(tr.y, 1.75)       # the ego never moved
    assert car.speed.iloc[-1] == 0.0 and gap.iloc[-1] > 2.0          # stopped, minGap short
    decel = -np.diff(car.speed.to_numpy()) / 0.05
    assert decel.max() <= 4.5 + 1e-6     # its class's comfortable decel: it braked in time
    # it started braking at a time to contact of about perception_ttc_s (5 s) + time_s (1 s)
    # before the time it would have hit the ego: gap at onset / 20 m/s
    onset = braking_onset(car)
    assert 3.0 < gap.loc[onset] / 20.0 < 4.2
    # without the reaction SUMO's own driver sees a standing vehicle of its lane and also
    # stops, but later
    s0, _, car0, gap0 = wrong_way(tmp_path, "no_react", 0.0, 800, False)
    assert s0["ego_reactions"] == 0 and s0["collisions"] == 0
    onset0 = braking_onset(car0)
    assert onset0 > onset + 0.3
    assert gap0.loc[onset0] < gap.loc[onset] - 8.0


def test_a_reacting_car_slows_down_well_before_a_moving_wrong_way_ego(tmp_path):
    # a wrong-way ego at 15 m/s keeps coming: no brake of the oncoming car avoids contact, but
    # a reacting one is nearly stopped by then; SUMO's own driver takes the ego for a car of
    # its lane driving away from it (docs/cosim.md) and brakes only in the last 1.2 s
    s, tr, car, gap = wrong_way(tmp_path, "react", 15.0, 500, True)
    s0, _, car0, gap0 = wrong_way(tmp_path, "no_react", 15.0, 500, False)
    assert s["ego_reactions"] == 1 and s0["ego_reactions"] == 0
    assert np.allclose(tr.y, 1.75) and np.allclose(np.diff(tr.x), 0.75)   # kept lane and speed

    def speed_at_gap(c, g, m):
        return c.speed[g <= m].iloc[0]

    # closing at 35 m/s: 3 s before contact the reacting car is braking, the other is not
    assert speed_at_gap(car, gap, 105.0) < 18.0 and speed_at_gap(car0, gap0, 105.0) == 20.0
    # 1 s before contact (35 m): the reacting car is below half its speed
    assert speed_at_gap(car, gap, 35.0) < 10.0
    assert speed_at_gap(car0, gap0, 35.0) > 17.0
    assert braking_onset(car) < braking_onset(car0) - 2.0
    # both meet the ego head on; the reacting car, nearly stopped, at a far lower speed: the
    # relative speed of the collision is the ego's 15 m/s plus the car's speed at that step
    for summary, c in ((s, car), (s0, car0)):
        assert summary["collision_kind"] == "head_on" and summary["collision_with"] == "oncoming"
        at = c.speed[np.isclose(c.index, summary["collision_t_s"], rtol=0, atol=1e-6)]
        assert summary["collision_rel_speed_mps"] == pytest.approx(15.0 + at.item(), abs=1e-5)
    assert s["collision_rel_speed_mps"] < 15.5 and s0["collision_rel_speed_mps"] > 25.0


def test_oncoming_decel_stops_the_car_within_its_share_of_the_gap():
    lim = driver_limits("passenger", {})
    # a standing ego: the whole gap less minGap is the car's
    a = oncoming_decel(102.5, 20.0, 0.0, lim, 4.5)
    assert a == pytest.approx(20.0 ** 2 / (2 * 100.0))
    # an ego braking as hard at the same speed: half of it
    assert oncoming_decel(102.5, 20.0, 20.0, lim, 4.5) == pytest.approx(20.0 ** 2 / (2 * 50.0))
    assert oncoming_decel(2.0, 20.0, 0.0, lim, 4.5) == math.inf      # inside its minGap
    # Krauss: behind a standing leader at gap minGap + v^2/(2b) + v tau the safe speed is v
    v = 20.0
    g = lim.min_gap + v * v / (2 * lim.decel) + v * lim.tau
    assert krauss_safe_speed(g, 0.0, lim) == pytest.approx(v, rel=1e-9)
