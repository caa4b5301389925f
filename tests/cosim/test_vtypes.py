"""Vehicle types in real SUMO (cosim/vtypes.py, docs/cosim.md "Vehicle types"): the class
defaults the project assumes are SUMO's, a truck accelerates at most at its class's limit (or
its sumo_params'), and the planner overtakes a 25 m truck."""
import libsumo
import numpy as np
import pandas as pd
import pytest

from cosim.runner import run_scenario
from cosim.scenario import parse_scenario
from cosim.sumo_sim import SumoSim
from cosim.vtypes import CLASSES, TypeTable
from ego.types import RoadGeometry
from sumo_net import build_network
from tests.conftest import make_scenario


def test_class_defaults_are_sumos_own():
    net = build_network(RoadGeometry("two_way", 1000.0, 3.5, 25.0))
    # bare vTypes of each class: whatever SUMO fills in is its class default
    xml = "<additional>" + "".join(f'<vType id="bare_{c}" vClass="{c}"/>' for c in CLASSES) \
        + "</additional>"
    with SumoSim(str(net), "two_way", 1000.0, 0.05, 1, 25.0, vtypes_xml=xml):
        for name, c in CLASSES.items():
            t = f"bare_{name}"
            assert libsumo.vehicletype.getAccel(t) == pytest.approx(c.accel), name
            assert libsumo.vehicletype.getDecel(t) == pytest.approx(c.decel), name
            assert libsumo.vehicletype.getEmergencyDecel(t) == pytest.approx(c.emergency_decel)
            assert libsumo.vehicletype.getTau(t) == pytest.approx(1.0)
            assert libsumo.vehicletype.getMinGap(t) == pytest.approx(2.5)
            if name != "passenger":      # the project's own passenger footprint and speed
                assert libsumo.vehicletype.getLength(t) == pytest.approx(c.length), name
                assert libsumo.vehicletype.getWidth(t) == pytest.approx(c.width), name
                assert libsumo.vehicletype.getMaxSpeed(t) == pytest.approx(c.max_speed), name


def test_the_run_types_carry_the_class_and_the_sumo_params():
    table = TypeTable(25.0)
    tid = table.type_id("truck", 16.5, 2.55, {"accel": 0.8, "tau": 1.5})
    net = build_network(RoadGeometry("two_way", 1000.0, 3.5, 25.0))
    with SumoSim(str(net), "two_way", 1000.0, 0.05, 1, 25.0, vtypes_xml=table.xml()):
        assert libsumo.vehicletype.getVehicleClass(tid) == "truck"
        assert libsumo.vehicletype.getAccel(tid) == 0.8
        assert libsumo.vehicletype.getLength(tid) == 16.5
        assert libsumo.vehicletype.getDecel(tid) == CLASSES["truck"].decel
        assert libsumo.vehicletype.getTau(tid) == 1.5


def accelerations(tmp_path, name, truck):
    scn = parse_scenario(make_scenario(
        simulation={"duration": 40, "step": 0.05, "seed": 1},
        ego={"x": 100, "speed": 0.0, "set_speed": 0.0},       # a standing ego, far behind
        traffic=[{"id": "truck", "lane": "ego", "x": 300, "speed": 0.0, "driver": "sumo",
                  "lane_changes": False, **truck}]), "test.yaml")
    # starting from rest, a sumo driver wants scenario speed 0: script its desired speed up
    out = tmp_path / name
    out.mkdir()
    run_scenario(scn, out)
    tf = pd.read_csv(out / "traffic.csv")
    v = tf[tf.id == "truck"].speed.to_numpy()
    return np.diff(v) / 0.05, v


@pytest.mark.parametrize("params, limit", [({}, CLASSES["truck"].accel), ({"accel": 0.8}, 0.8)])
def test_a_truck_accelerates_at_most_at_its_limit(tmp_path, params, limit):
    a, v = accelerations(tmp_path, "truck", {
        "vtype": "truck", "sumo_params": params,
        "speed_changes": [{"at": 0.0, "speed": 30.0, "accel": 5.0}]})
    assert a.max() <= limit + 1e-9
    assert a.max() >= limit - 0.05          # and it does use it: not a test that cannot fail
    assert v[-1] > 20.0


def test_the_planner_overtakes_a_25_m_truck_without_collision(tmp_path):
    scn = parse_scenario(make_scenario(
        road={"layout": "two_way", "length": 3000, "lane_width": 3.5, "speed_limit": 25.0},
        simulation={"duration": 60, "step": 0.05, "seed": 1},
        ego={"x": 100, "speed": 20.0, "set_speed": 24.0},
        planner={"enabled": True},
        traffic=[{"id": "truck", "lane": "ego", "x": 180, "speed": 16.0, "vtype": "truck",
                  "length": 25.0, "width": 2.55, "driver": "constant"}]), "test.yaml")
    out = tmp_path / "long"
    out.mkdir()
    s = run_scenario(scn, out)
    assert s["collisions"] == 0 and s["sumo_collisions"] == 0
    assert s["outcome"] == "overtake" and s["overtakes"] == 1
    # the footprints never came closer than the ego's margins, along a 25 m body: the planner
    # used the truck's length (a 4.6 m assumption would cut in across the truck's cab)
    assert s["min_lateral_clearance_m"] > 0.5
    assert s["min_cut_in_time_gap_s"] > 0.5
    tr = pd.read_csv(out / "trace.csv")
    tf = pd.read_csv(out / "traffic.csv")
    truck = tf[tf.id == "truck"].set_index("t").x
    back = tr[(tr.t > 5) & (tr.y < -1.0)].set_index("t")      # back in its own lane
    ahead = back.x - truck.loc[back.index]
    passed = back[ahead > 0]
    # once back in its lane ahead of the truck, the ego's rear is clear of the truck's front
    assert (passed.x - 4.63 / 2 - (truck.loc[passed.index] + 12.5) > 0).all()
