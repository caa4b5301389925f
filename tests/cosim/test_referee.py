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


# collision kinds (cosim/collision_kind.py): the step before the contact tells which faces met

EGO_LANE = -1.75


def first_collision(before, now, ego_vx=20.0):
    """Two steps of the referee, a vehicle (id, x, y, vx, psi, length, width) before and at
    the contact; the ego at x = 100 in its lane (or where `now` puts it)."""
    ref = Referee(3.5, 4.6, 1.8, 0.05)
    ego = EgoState(100.0, EGO_LANE, 0.0, ego_vx, 0.0, 0.0)
    ref.update(0.0, ego, snap(0.0, before), [])
    assert ref.collisions == 0
    ref.update(0.05, ego, snap(0.05, now), [])
    assert ref.collisions == 1 and len(ref.collision_log) == 1
    return ref.collision_log[0]


@pytest.mark.parametrize(("before", "now", "kind", "rel_speed"), [
    # closing on a slower car ahead: bumper gap 0.4 m, then 0.6 m of overlap
    (("a", 105.0, EGO_LANE, 15.0, 0.0, 4.6, 1.8), ("a", 104.0, EGO_LANE, 15.0, 0.0, 4.6, 1.8),
     "rear_end", 5.0),
    # a faster car from behind
    (("b", 95.0, EGO_LANE, 26.0, 0.0, 4.6, 1.8), ("b", 96.0, EGO_LANE, 26.0, 0.0, 4.6, 1.8),
     "struck_from_behind", 6.0),
    # an oncoming car in the ego's lane
    (("c", 106.0, EGO_LANE, -20.0, math.pi, 4.6, 1.8), ("c", 104.0, EGO_LANE, -20.0, math.pi, 4.6, 1.8),
     "head_on", 40.0),
    # a car beside the ego moves into its lane (SUMO's lane change: a jump across)
    (("d", 101.0, 1.75, 21.0, 0.0, 4.6, 1.8), ("d", 101.0, 0.0, 21.0, 0.0, 4.6, 1.8),
     "sideswipe_same", 1.0),
    # an oncoming car beside the ego drifts into it
    (("e", 100.0, 1.75, -20.0, math.pi, 4.6, 1.8), ("e", 100.0, 0.0, -20.0, math.pi, 4.6, 1.8),
     "sideswipe_opposite", 40.0),
])
def test_collision_kind_and_speed_from_the_step_before(before, now, kind, rel_speed):
    hit = first_collision(before, now)
    assert hit.vehicle == before[0] and hit.t == 0.05
    assert hit.kind == kind
    assert hit.rel_speed == pytest.approx(rel_speed)


def test_contact_axis_of_a_corner_is_the_gap_that_closed_last():
    from cosim.collision_kind import contact_axis
    # along x 0.5 m closed to -1.5 m (at a quarter of the step), across 0.1 m to -0.1 m (at
    # half of it): the sides met last, so they are what touched
    assert contact_axis((0.5, 0.1), (-1.5, -0.1)) == "y"
    assert contact_axis((0.1, 0.5), (-0.1, -1.5)) == "x"
    # no step before: the axis of least penetration
    assert contact_axis(None, (-0.3, -1.0)) == "x"
    assert contact_axis(None, (-1.0, -0.3)) == "y"


def test_a_vehicle_that_appears_overlapping_gets_a_kind_from_its_overlap():
    ref = Referee(3.5, 4.6, 1.8, 0.05)
    ego = EgoState(100.0, EGO_LANE, 0.0, 20.0, 0.0, 0.0)
    ref.update(0.0, ego, snap(0.0), [])
    # 0.3 m of overlap along x, the whole width across: it met the ego's front
    ref.update(0.05, ego, snap(0.05, ("new", 104.3, EGO_LANE, 10.0, 0.0, 4.6, 1.8)), [])
    assert [(c.vehicle, c.kind) for c in ref.collision_log] == [("new", "rear_end")]


def test_each_collision_episode_is_described_and_sumo_alone_gives_no_kind():
    ref = Referee(3.5, 4.6, 1.8, 0.05)
    ego = EgoState(100.0, EGO_LANE, 0.0, 20.0, 0.0, 0.0)
    seq = [105.0, 104.0, 104.0, 106.0, 104.5]       # apart, touching twice, apart, touching
    for k, x in enumerate(seq):
        ref.update(k * 0.05, ego, snap(k * 0.05, ("a", x, EGO_LANE, 15.0, 0.0, 4.6, 1.8)), [])
    assert ref.collisions == 2
    assert [(c.t, c.kind) for c in ref.collision_log] == [(0.05, "rear_end"), (0.2, "rear_end")]
    only_sumo = Referee(3.5, 4.6, 1.8, 0.05)
    only_sumo.update(0.0, ego, snap(0.0, ("a", 110.0, EGO_LANE, 15.0, 0.0, 4.6, 1.8)),
                     [("a", "collision")])
    assert only_sumo.sumo_collisions == 1 and only_sumo.collision_log == []
