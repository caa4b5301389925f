"""sumo.log of a run directory names why SUMO refused an insertion (cosim/insertion.py,
cosim/sumo_log.py), in real SUMO."""

from cosim.runner import run_scenario
from cosim.scenario import parse_scenario
from tests.conftest import make_scenario


def run(tmp_path, **blocks):
    scn = parse_scenario(make_scenario(**blocks), "test.yaml")
    out = tmp_path / "run"
    out.mkdir()
    return run_scenario(scn, out), (out / "sumo.log").read_text()


def test_a_baseline_ego_refused_behind_a_truck_is_told_why(tmp_path):
    s, log = run(tmp_path, ego={"x": 100, "speed": 20.0, "set_speed": 20.0, "driver": "sumo"},
                 traffic=[{"id": "truck", "lane": "ego", "x": 112, "speed": 10.0,
                           "vtype": "truck"}])
    assert s["outcome"] == "error" and s["end_reason"] == "error"
    reason = s["error"]
    assert "SUMO did not insert the ego at t = 0" in reason
    assert "6.1 m behind 'truck' (10 m/s ahead), it needs about 55.8 m" in reason
    assert "left the SUMO network" not in reason
    assert f"cosim: {reason}" in log.splitlines()


def test_a_refused_traffic_vehicle_is_named_in_sumo_log(tmp_path):
    s, log = run(tmp_path, ego={"x": 100, "speed": 20.0, "set_speed": 20.0},
                 traffic=[{"id": "a", "lane": "ego", "x": 400, "speed": 5.0, "driver": "sumo"},
                          {"id": "b", "lane": "ego", "x": 395, "speed": 25.0, "driver": "sumo"}])
    assert s["vehicles_not_inserted"] == 1
    lines = [ln for ln in log.splitlines() if ln.startswith("cosim: SUMO did not insert 'b'")]
    assert len(lines) == 1
    assert "0.4 m behind 'a'" in lines[0] and "start it further back or slower" in lines[0]


def test_sumo_log_holds_sumos_own_warnings(tmp_path):
    # a constant driver runs into a standing car: SUMO warns of the collision
    s, log = run(tmp_path, ego={"x": 100, "speed": 10.0, "set_speed": 10.0},
                 simulation={"duration": 20, "step": 0.05, "seed": 1},
                 traffic=[{"id": "still", "lane": "ego", "x": 700, "speed": 0.0},
                          {"id": "ram", "lane": "ego", "x": 600, "speed": 20.0}])
    assert s["collisions"] == 0
    assert "Warning: Vehicle 'ram'; collision with vehicle 'still'" in log
