"""Closed-loop runs in real SUMO: cruise, ACC, a follower that brakes, a crash, determinism."""
import numpy as np
import pandas as pd
import pytest

from cosim.runner import run_scenario
from cosim.scenario import parse_scenario
from tests.conftest import make_scenario


def run(tmp_path, name="run", **blocks):
    scn = parse_scenario(make_scenario(**blocks), "test.yaml")
    out = tmp_path / name
    out.mkdir()
    summary = run_scenario(scn, out)
    files = {f: pd.read_csv(out / f"{f}.csv") for f in ("trace", "plans", "traffic")}
    return summary, files


def test_cruise_control_holds_the_set_speed_on_a_free_road(tmp_path):
    s, f = run(tmp_path, ego={"x": 100, "speed": 15.0, "set_speed": 22.0},
               simulation={"duration": 40, "step": 0.05, "seed": 1})
    tr = f["trace"]
    assert s["outcome"] == "no_overtake" and s["collisions"] == 0
    assert (tr["mode"] == "cruise").all()
    late = tr[tr.t >= 25]
    assert abs(late.vx.mean() - 22.0) < 0.1 and late.vx.max() - late.vx.min() < 0.2
    assert tr.vx.max() < 22.5                       # no big overshoot
    assert np.allclose(tr.y, -1.75, atol=1e-9)      # straight road, no steering needed
    assert len(tr) == 801 and tr.t.iloc[-1] == 40.0


def test_acc_follows_a_slower_leader_at_the_set_time_gap(tmp_path):
    time_gap, standstill = 1.5, 5.0
    s, f = run(tmp_path, ego={"x": 100, "speed": 22.0, "set_speed": 22.0},
               simulation={"duration": 60, "step": 0.05, "seed": 1},
               control={"time_gap": time_gap, "standstill_gap": standstill},
               traffic=[{"id": "lead", "lane": "ego", "x": 180, "speed": 15.0}])
    assert s["collisions"] == 0 and s["sumo_collisions"] == 0 and s["outcome"] == "no_overtake"
    tr, tf = f["trace"], f["traffic"]
    lead = tf[tf.id == "lead"].set_index("t")
    late = tr[tr.t >= 45].set_index("t")
    gap = lead.loc[late.index, "x"] - late.x - (4.6 + 4.63) / 2    # bumper to bumper
    desired = standstill + time_gap * late.vx
    assert (tr.loc[tr.t > 5, "mode"] == "follow").all()
    assert np.all(np.abs(gap / desired - 1.0) < 0.05)
    assert np.all(np.abs(late.vx - 15.0) < 0.1)
    assert s["min_gap_m"] > 15.0


def test_sumo_follower_behind_a_braking_ego_brakes_and_keeps_a_gap(tmp_path):
    # the leader brakes 20 -> 5 m/s at 4 m/s^2; the ego (ACC) brakes; SUMO's follower must too
    s, f = run(tmp_path, ego={"x": 200, "speed": 20.0, "set_speed": 20.0},
               simulation={"duration": 30, "step": 0.05, "seed": 1},
               traffic=[{"id": "lead", "lane": "ego", "x": 245, "speed": 20.0,
                         "speed_changes": [{"at": 8, "speed": 5, "accel": 4}]},
                        {"id": "follower", "lane": "ego", "x": 160, "speed": 20.0, "driver": "sumo",
                         "lane_changes": False}])
    assert s["collisions"] == 0 and s["sumo_collisions"] == 0
    tr, tf = f["trace"].set_index("t"), f["traffic"]
    fol = tf[tf.id == "follower"].set_index("t")
    assert tr.loc[20:, "vx"].max() < 6.0            # the ego really braked
    assert fol.loc[22:, "speed"].max() < 6.0        # and so did SUMO's follower
    assert np.allclose(fol.y, -1.75)                # it stayed behind the ego, in its lane
    gap = tr.x - fol.x.reindex(tr.index) - (4.6 + 4.63) / 2
    assert gap.min() > 1.0


def test_scripted_crash_is_seen_by_the_referee_and_by_sumo(tmp_path):
    # a constant-speed car from behind ignores the ego and runs into it
    s, f = run(tmp_path, ego={"x": 300, "speed": 15.0, "set_speed": 15.0},
               simulation={"duration": 20, "step": 0.05, "seed": 1},
               traffic=[{"id": "rammer", "lane": "ego", "x": 240, "speed": 25.0}])
    assert s["outcome"] == "collision"
    assert s["collisions"] == 1
    assert s["sumo_collisions"] >= 1
    assert s["min_gap_m"] == 0.0
    # 60 m - 4.6 m of bumper gap at 10 m/s closing: contact near t = 5.4 s; then stop 1 s later
    assert 5.0 < s["sim_time_s"] < 7.0 and s["end_reason"] == "collision"
    assert s["min_ttc_s"] is not None and s["min_ttc_s"] < 0.2
    # the referee tells who hit whom: the rammer struck the ego's rear at about 25 - 15 m/s
    assert s["collision_kind"] == "struck_from_behind" and s["collision_with"] == "rammer"
    assert 5.0 < s["collision_t_s"] < 5.8
    assert_rel_speed_from_the_files(s, f, "rammer")


def assert_rel_speed_from_the_files(s, f, vid):
    """collision_rel_speed_mps is |ego's speed - the other's| along x at collision_t_s, read
    back from trace.csv and traffic.csv (the ego drives straight: its speed along x is vx)."""
    tr, tf = f["trace"], f["traffic"]
    other = tf[tf.id == vid]
    t = s["collision_t_s"]          # rounded to 6 decimals, the files' t is k * step

    def at(df, col):
        return df.loc[np.isclose(df.t, t, rtol=0, atol=1e-6), col].item()
    assert s["collision_rel_speed_mps"] == pytest.approx(abs(at(tr, "vx") - at(other, "speed")),
                                                         abs=1e-5)


def test_a_leader_stopping_dead_is_a_rear_end_collision(tmp_path):
    # the leader, 3.4 m ahead at 20 m/s, stops in 1 s (20 m/s^2, a crash of its own): the
    # ego's guard brakes at its 8 m/s^2 but cannot stop in time
    s, f = run(tmp_path, ego={"x": 200, "speed": 20.0, "set_speed": 20.0},
               simulation={"duration": 20, "step": 0.05, "seed": 1}, planner={"enabled": False},
               traffic=[{"id": "lead", "lane": "ego", "x": 208, "speed": 20.0,
                         "speed_changes": [{"at": 0.5, "speed": 0, "accel": 20}]}])
    assert s["outcome"] == "collision" and s["collisions"] == 1
    assert s["collision_kind"] == "rear_end" and s["collision_with"] == "lead"
    tr = f["trace"]
    assert tr.vx[np.isclose(tr.t, s["collision_t_s"], rtol=0, atol=1e-6)].item() < 19.0  # braking
    assert_rel_speed_from_the_files(s, f, "lead")
    assert s["collision_rel_speed_mps"] > 5.0


def test_same_scenario_and_seed_give_identical_trace_twice(tmp_path):
    blocks = dict(ego={"x": 100, "speed": 20.0, "set_speed": 22.0},
                  simulation={"duration": 30, "step": 0.05, "seed": 11},
                  traffic=[{"id": "lead", "lane": "ego", "x": 200, "speed": 14.0}],
                  flows=[{"id": "onc", "lane": "left", "rate": 900, "speed": {"mean": 21, "std": 2}},
                         {"id": "behind", "lane": "ego", "rate": 200, "speed": 18, "prefill": False}])
    run(tmp_path, "a", **blocks)
    run(tmp_path, "b", **blocks)
    for name in ("trace.csv", "traffic.csv"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name
    blocks["simulation"] = {"duration": 30, "step": 0.05, "seed": 12}
    run(tmp_path, "c", **blocks)
    assert (tmp_path / "a" / "traffic.csv").read_bytes() != (tmp_path / "c" / "traffic.csv").read_bytes()


def test_oncoming_flow_prefills_the_road_at_its_density(tmp_path):
    rate, v = 720.0, 20.0             # veh/h, m/s -> mean spacing v / (rate / 3600) = 100 m
    s, f = run(tmp_path, road={"layout": "two_way", "length": 10000, "lane_width": 3.5, "speed_limit": 25},
               ego={"x": 100, "speed": 20.0, "set_speed": 20.0, "sensor_range": 5000},
               simulation={"duration": 0.05, "step": 0.05, "seed": 3},
               flows=[{"id": "onc", "lane": "left", "rate": rate, "speed": v, "driver": "constant"}])
    t0 = f["traffic"][f["traffic"].t == 0]
    n = len(t0[t0.x < 5100])          # within the 5 km sensor radius
    assert 35 < n < 65                # 50 expected (Poisson, sd ~7)
    assert (t0.lane == "left").all() and np.allclose(t0.speed, v)
