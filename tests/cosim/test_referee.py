"""The referee's geometry and bookkeeping against hand-computed cases (no SUMO needed)."""
import math

import numpy as np
import pytest

from cosim import geometry
from cosim.referee import Referee
from ego.types import EgoState, TrafficSnapshot


def snap(t, *vehicles):
    """vehicles: (id, x, y, vx, psi, length, width)"""
    if not vehicles:
        return TrafficSnapshot.empty(t)
    cols = list(zip(*vehicles, strict=True))
    return TrafficSnapshot(t, tuple(cols[0]), *(np.array(c, float) for c in cols[1:]))


def test_rectangle_distance_and_overlap_analytic():
    a = (0.0, 0.0, 0.0, 4.0, 2.0)
    assert geometry.distance(a, (10.0, 0.0, 0.0, 4.0, 2.0)) == pytest.approx(6.0)
    assert geometry.distance(a, (0.0, 5.0, 0.0, 4.0, 2.0)) == pytest.approx(3.0)
    # corner to corner: gaps of 3 m in x and 4 m in y -> 5 m
    assert geometry.distance(a, (7.0, 6.0, 0.0, 4.0, 2.0)) == pytest.approx(5.0)
    assert geometry.overlap(a, (3.9, 0.0, 0.0, 4.0, 2.0))
    assert not geometry.overlap(a, (4.01, 0.0, 0.0, 4.0, 2.0))
    # a rotated rectangle whose corner pokes into the box: overlap only the SAT sees
    b = (0.0, 2.3, math.pi / 4, 2.0, 2.0)        # its lowest corner at y = 2.3 - sqrt(2) = 0.886
    assert geometry.overlap(a, b)
    c = (0.0, 2.6, math.pi / 4, 2.0, 2.0)        # corner at 1.186: 0.186 above the box
    assert not geometry.overlap(a, c)
    assert geometry.distance(a, c) == pytest.approx(2.6 - math.sqrt(2) - 1.0)


def test_head_on_ttc_collision_episodes_and_outcome():
    ref = Referee(3.5, 4.6, 1.8, 0.05)
    ego = EgoState(100.0, 1.75, 0.0, 20.0, 0.0, 0.0)          # in the left lane
    ref.update(0.0, ego, snap(0.0, ("onc", 200.0, 1.75, -20.0, math.pi, 4.6, 1.8)), [])
    # bumper gap 100 - 4.6 = 95.4 m at 40 m/s closing
    assert ref.min_ttc == pytest.approx(95.4 / 40.0)
    assert ref.time_in_left == pytest.approx(0.05)
    ref.update(0.05, ego, snap(0.05, ("onc", 103.0, 1.75, -20.0, math.pi, 4.6, 1.8)), [])
    ref.update(0.10, ego, snap(0.10, ("onc", 101.0, 1.75, -20.0, math.pi, 4.6, 1.8)), [])
    assert ref.collisions == 1                # one episode, two overlapping steps
    assert ref.min_gap == 0.0 and ref.outcome() == "collision"
    assert ref.first_collision_t == pytest.approx(0.05)


def test_no_ttc_for_a_car_in_the_next_lane():
    ref = Referee(3.5, 4.6, 1.8, 0.05)
    ego = EgoState(100.0, -1.75, 0.0, 20.0, 0.0, 0.0)
    ref.update(0.0, ego, snap(0.0, ("onc", 200.0, 1.75, -20.0, math.pi, 4.6, 1.8)), [])
    assert math.isinf(ref.min_ttc)
    assert ref.min_gap == pytest.approx(math.hypot(100 - 4.6, 3.5 - 1.8))   # corner to corner
    assert ref.outcome() == "no_overtake"


def test_overtake_counted_once_when_back_in_lane_ahead():
    ref = Referee(3.5, 4.6, 1.8, 0.05)
    lead = lambda t, x: snap(t, ("lead", x, -1.75, 15.0, 0.0, 4.6, 1.8))  # noqa: E731
    ref.update(0.0, EgoState(100.0, -1.75, 0.0, 20.0, 0, 0), lead(0.0, 150.0), [])
    ref.update(1.0, EgoState(150.0, 1.75, 0.0, 20.0, 0, 0), lead(1.0, 150.0), [])
    # ahead of the lead but still in the left lane: not yet
    ref.update(2.0, EgoState(160.0, 1.75, 0.0, 20.0, 0, 0), lead(2.0, 150.0), [])
    assert ref.overtakes == 0
    ref.update(3.0, EgoState(170.0, -1.75, 0.0, 20.0, 0, 0), lead(3.0, 150.0), [])
    ref.update(4.0, EgoState(180.0, -1.75, 0.0, 20.0, 0, 0), lead(4.0, 150.0), [])
    assert ref.overtakes == 1 and ref.outcome() == "overtake"
    assert ref.overtake_duration == pytest.approx(2.0)   # left at t = 1, done at t = 3


def test_aborted_unfinished_and_off_road():
    ref = Referee(3.5, 4.6, 1.8, 0.05)
    ref.update(0.0, EgoState(100.0, 1.0, 0.0, 20.0, 0, 0), snap(0.0), [])
    # the run would end here, still in the left lane: no overtake, flagged unfinished
    assert ref.outcome() == "no_overtake" and ref.unfinished_overtake
    ref.update(0.05, EgoState(101.0, -1.75, 0.0, 20.0, 0, 0), snap(0.05), [])
    assert ref.outcome() == "aborted" and not ref.unfinished_overtake
    ref.update(0.1, EgoState(102.0, -3.0, 0.0, 20.0, 0, 0), snap(0.1), [])   # edge at -3.5
    assert ref.off_road and ref.outcome() == "off_road"


def test_sumo_reports_count_as_second_opinion():
    ref = Referee(3.5, 4.6, 1.8, 0.05)
    ego = EgoState(100.0, -1.75, 0.0, 20.0, 0, 0)
    for k in range(3):
        ref.update(k * 0.05, ego, snap(k * 0.05), [("lead", "collision")])
    assert ref.sumo_collisions == 1 and ref.collisions == 0
    assert ref.outcome() == "collision"
