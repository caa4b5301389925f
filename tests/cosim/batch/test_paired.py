"""Paired designs (`pair_by`) and extending a batch with --resume: the runs of one sampled point
share every draw and the seed whatever the sampling, the earlier runs of an extended batch are
unchanged, and a Latin hypercube (which cannot be extended) is refused with the reason."""
import json

import pandas as pd
import pytest

import tests.batch_helpers as H
from cosim.batch.batch_file import load_batch
from cosim.batch.paired import mcnemar_p, paired_table
from cosim.batch.plan import plan_runs
from cosim.batch.runner import run_batch
from cosim.errors import InputError

VARY = {"ego.driver": {"choice": ["planner", "sumo"]},
        "traffic.lead.speed": {"uniform": [12, 17]},
        "traffic.oncoming_car.x": {"range": [800, 2000, 400]},
        "flows.oncoming.rate": {"int_uniform": [0, 300]}}


def batch_file(tmp_path, **kw):
    H.write_base(tmp_path)
    spec = {"scenario": "base.yaml", "seed": 5, "vary": VARY, **kw}
    return H.write_batch(tmp_path, spec, name=f"b_{kw.get('sampling', 'random')}_{kw.get('runs')}.yaml")


def without(values: dict, path: str) -> dict:
    return {k: v for k, v in values.items() if k != path}


@pytest.mark.parametrize("sampling, runs", [("random", 6), ("lhs", 6), ("grid", None)])
def test_each_point_runs_every_paired_value_on_the_same_draws_and_seed(tmp_path, sampling, runs):
    b = load_batch(batch_file(tmp_path, sampling=sampling, runs=runs, pair_by=["ego.driver"])
                   if sampling != "grid" else _grid_batch(tmp_path))
    plans = plan_runs(b)
    points = b.points
    assert b.pair_size == 2 and len(plans) == 2 * points
    for i in range(points):
        a, c = plans[2 * i], plans[2 * i + 1]
        assert a.values["ego.driver"] == "planner" and c.values["ego.driver"] == "sumo"
        assert without(a.values, "ego.driver") == without(c.values, "ego.driver")
        assert a.seed == c.seed
        assert without(a.data, "ego") == without(c.data, "ego")      # flows draw from the seed
    # different points: different draws and seeds
    assert len({p.seed for p in plans}) == points
    assert len({json.dumps(without(p.values, "ego.driver")) for p in plans}) == points


def _grid_batch(tmp_path):
    H.write_base(tmp_path)
    return H.write_batch(tmp_path, {"scenario": "base.yaml", "seed": 5, "sampling": "grid",
                                    "vary": {"ego.driver": {"choice": ["planner", "sumo"]},
                                             "traffic.oncoming_car.x": {"range": [800, 2000, 400]},
                                             "traffic.lead.speed": {"choice": [13, 15]}},
                                    "pair_by": ["ego.driver"]}, name="grid.yaml")


def test_grid_pairing_covers_the_other_cells_once(tmp_path):
    b = load_batch(_grid_batch(tmp_path))
    plans = plan_runs(b)
    assert b.points == 4 * 2 and len(plans) == 16          # 4 distances x 2 speeds, x 2 drivers
    cells = [(p.values["traffic.oncoming_car.x"], p.values["traffic.lead.speed"]) for p in plans[::2]]
    assert len(set(cells)) == 8


def test_unpaired_random_draws_are_unchanged_by_the_new_code(tmp_path):
    """Without pair_by, run i is its own point: the seeds are run_seed(seed, i) as before."""
    from cosim.batch.sampling import run_seed

    b = load_batch(batch_file(tmp_path, runs=4))
    assert [p.seed for p in plan_runs(b)] == [run_seed(5, i) for i in range(4)]


def test_pair_by_checks(tmp_path):
    H.write_base(tmp_path)
    for pair_by, msg in ((["traffic.lead.x"], "pair_by[0]: 'traffic.lead.x' is not a varied path"),
                         (["traffic.lead.speed"], "a paired path needs listed values"),
                         (["ego.driver", "ego.driver"], "pair_by[1]: 'ego.driver' is listed twice")):
        f = H.write_batch(tmp_path, {"scenario": "base.yaml", "runs": 3, "vary": VARY,
                                     "pair_by": pair_by})
        with pytest.raises(InputError) as e:
            load_batch(f)
        assert any(msg in p for p in e.value.problems), e.value.problems
    f = H.write_batch(tmp_path, {"scenario": "base.yaml", "sampling": "grid", "pair_by": ["ego.driver"],
                                 "paired": ["ego.driver"],
                                 "vary": {"ego.driver": {"choice": ["planner", "sumo"]}}})
    with pytest.raises(InputError) as e:
        load_batch(f)
    assert any("paired and pair_by: choose one" in p for p in e.value.problems)


def test_raising_runs_with_resume_extends_the_batch(tmp_path):
    small = batch_file(tmp_path, runs=3, pair_by=["ego.driver"])
    out = tmp_path / "out"
    first = run_batch(small, out, workers=1, run_fn=H.fake_run, progress=False)
    assert first.done == 6
    big = batch_file(tmp_path, runs=5, pair_by=["ego.driver"])
    more = run_batch(big, out, workers=1, run_fn=H.fake_run, resume=True, progress=False)
    assert more.done == 10 and more.ran == 4             # only the 2 new points, x 2 drivers
    fresh = run_batch(big, tmp_path / "fresh", workers=1, run_fn=H.fake_run, progress=False)
    cols = [c for c in fresh.table.columns if c != "wall_time_s"]
    pd.testing.assert_frame_equal(more.table[cols], fresh.table[cols])
    paired = pd.read_csv(out / "paired.csv")
    assert paired.loc[0, "pairs"] == 5 and paired.loc[0, "compared"] == "sumo"


def test_lhs_cannot_be_extended(tmp_path):
    out = tmp_path / "out"
    run_batch(batch_file(tmp_path, runs=3, sampling="lhs"), out, workers=1, run_fn=H.fake_run,
              progress=False)
    with pytest.raises(InputError) as e:
        run_batch(batch_file(tmp_path, runs=5, sampling="lhs"), out, workers=1,
                  run_fn=H.fake_run, resume=True, progress=False)
    assert "cannot be extended with --resume" in e.value.problems[0]


def test_paired_table_counts_discordant_pairs():
    rows = []
    outcomes = [("overtake", "overtake"), ("overtake", "no_overtake"), ("overtake", "no_overtake"),
                ("no_overtake", "overtake"), ("collision", "no_overtake"), ("overtake", "error")]
    for i, (a, b) in enumerate(outcomes):
        rows.append({"run": 2 * i, "outcome": a, "min_ttc_s": 2.0, "time_in_left_lane_s": 5.0})
        rows.append({"run": 2 * i + 1, "outcome": b, "min_ttc_s": 3.0 + i,
                     "time_in_left_lane_s": 4.0})
    t = paired_table(pd.DataFrame(rows), ["planner", "sumo"], 2).iloc[0]
    assert t["pairs"] == 5                                  # the error run's point is left out
    assert (t["both_overtake"], t["only_reference"], t["only_compared"]) == (1, 2, 1)
    assert t["collision_runs_reference"] == 1 and t["collision_runs_compared"] == 0
    assert t["mean_diff_min_ttc_s"] == pytest.approx((1 + 2 + 3 + 4 + 5) / 5)
    assert t["mean_diff_time_in_left_lane_s"] == pytest.approx(-1.0)
    assert t["mcnemar_p"] == pytest.approx(1.0)
    assert mcnemar_p(10, 0) == pytest.approx(2 * 0.5 ** 10)
