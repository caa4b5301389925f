"""The bundled dense left-lane scenario (scenarios/dense_left_lane.yaml), in real SUMO: the
stream's drivers change lanes among themselves, the ego merges into a gap of the stream, and
the SUMO driver it merges ahead of slows down for it and keeps a safe gap."""
import numpy as np
import pandas as pd
import yaml

from cosim.runner import run_scenario
from cosim.scenario import parse_scenario
from tests.conftest import SCENARIOS

EGO_L = 4.63


def test_the_ego_merges_into_the_dense_stream_and_its_follower_yields(tmp_path):
    d = yaml.safe_load((SCENARIOS / "dense_left_lane.yaml").read_text())
    s = run_scenario(parse_scenario(d, "dense_left_lane.yaml"), tmp_path)
    assert s["outcome"] == "overtake" and s["collisions"] == 0 and s["sumo_collisions"] == 0
    assert s["min_ttc_s"] > 1.0 and s["min_cut_in_time_gap_s"] > 1.0
    tf = pd.read_csv(tmp_path / "traffic.csv")
    tr = pd.read_csv(tmp_path / "trace.csv").set_index("t")
    stream = tf[tf.id.str.startswith("adjacent.")].sort_values(["id", "t"])
    changes = stream.groupby("id").sumo_lane.apply(lambda ln: int((ln != ln.shift()).sum() - 1))
    assert (changes > 0).sum() >= 3          # SUMO's drivers change lanes among themselves
    # the merge: the ego's front bumper crosses into the left lane (SUMO maps it there)
    front_y = tr.y + 0.5 * EGO_L * np.sin(tr.psi)
    t_merge = front_y[front_y > 0].index[0]
    at = tf[(np.isclose(tf.t, t_merge)) & (tf.y > 0) & (tf.x < tr.x[t_merge])].sort_values("x")
    follower = tf[tf.id == at.id.iloc[-1]].set_index("t")
    v0 = follower.speed[t_merge]
    assert v0 > tr.vx[t_merge] + 1.0          # it was closing in on the merging ego
    after = follower.loc[t_merge:t_merge + 8.0]
    assert after.speed.min() < v0 - 0.5       # it slowed down for the ego (SUMO's car following)
    ego_x = tr.x.reindex(after.index)
    in_left = (tr.y.reindex(after.index) > 0.0)
    gap = (ego_x - EGO_L / 2 - (after.x + 4.6 / 2))[in_left]
    assert gap.min() > 10.0                   # and kept clear of it
