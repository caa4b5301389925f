"""Variants (docs/formats.md "Variants"): named sets of values that every sampled point is run
with, on the same draws and seed. The design is the paired design over the names, each run's
scenario holds its variant's values, the tables follow the file's order, and every mistake in
a variant is named with the file, the variant and the path."""
import json

import pandas as pd
import pytest
import yaml

import tests.batch_helpers as H
from cosim.batch.batch_file import VARIANT, load_batch
from cosim.batch.plan import plan_runs
from cosim.batch.report import report
from cosim.batch.runner import run_batch
from cosim.errors import InputError

VARY = {"traffic.oncoming_car.x": {"range": [800, 2000, 400]},
        "flows.oncoming.rate": {"int_uniform": [0, 300]}}
# listed against the alphabet: the tables must keep this order
VARIANTS = {"slow leader": {"traffic.lead.speed": 14.0},
            "fast leader": {"traffic.lead.speed": 17.0, "planner.replan_period": 1.0}}


def batch_file(tmp_path, **kw):
    H.write_base(tmp_path)
    spec = {"scenario": "base.yaml", "seed": 5, "runs": 4, "sampling": "lhs", "vary": VARY,
            "variants": VARIANTS, **kw}
    return H.write_batch(tmp_path, spec)


def test_each_point_runs_every_variant_with_its_values_on_the_same_draws_and_seed(tmp_path):
    b = load_batch(batch_file(tmp_path))
    assert b.pair_by == [VARIANT] and b.pair_size == 2 and b.runs == 8
    assert b.group_by == [VARIANT]                      # the default grouping
    plans = plan_runs(b, tmp_path / "out")
    for i in range(4):
        slow, fast = plans[2 * i], plans[2 * i + 1]
        assert (slow.values[VARIANT], fast.values[VARIANT]) == ("slow leader", "fast leader")
        assert slow.seed == fast.seed
        assert {k: v for k, v in slow.values.items() if k != VARIANT} == \
            {k: v for k, v in fast.values.items() if k != VARIANT}
        lead = [v for v in slow.data["traffic"] if v["id"] == "lead"][0]
        assert lead["speed"] == 14.0 and slow.data["planner"]["replan_period"] == 2
        lead = [v for v in fast.data["traffic"] if v["id"] == "lead"][0]
        assert lead["speed"] == 17.0 and fast.data["planner"]["replan_period"] == 1.0
        assert VARIANT not in slow.data                  # a name, not a scenario key
        # the run's own file reproduces it: the variant's values are in it
        again = yaml.safe_load(open(fast.source, encoding="utf-8"))
        assert again == fast.data
    assert len({p.seed for p in plans}) == 4


def test_variants_are_the_paired_design_over_their_values(tmp_path):
    """Two variants that set ego.driver give the runs of `pair_by: [ego.driver]`: the same seeds
    and the same resolved scenarios, point by point."""
    H.write_base(tmp_path)
    common = {"scenario": "base.yaml", "seed": 9, "runs": 5, "sampling": "random", "vary": VARY}
    v = load_batch(H.write_batch(tmp_path, {**common, "variants": {
        "planner": {"ego.driver": "planner"}, "sumo": {"ego.driver": "sumo"}}}, name="v.yaml"))
    p = load_batch(H.write_batch(tmp_path, {**common, "vary": {
        "ego.driver": {"choice": ["planner", "sumo"]}, **VARY}, "pair_by": ["ego.driver"]},
        name="p.yaml"))
    a, b = plan_runs(v), plan_runs(p)
    assert [r.seed for r in a] == [r.seed for r in b]
    assert [r.data for r in a] == [r.data for r in b]


def test_tables_follow_the_file_and_compare_with_the_first_variant(tmp_path):
    out = tmp_path / "o"
    res = run_batch(batch_file(tmp_path), out, workers=1, run_fn=H.fake_run, progress=False)
    runs = pd.read_csv(out / "runs.csv")
    assert list(runs[VARIANT]) == ["slow leader", "fast leader"] * 4
    assert list(res.summary[VARIANT]) == ["slow leader", "fast leader"]
    # the fake run overtakes a leader slower than 16.5 m/s with the oncoming car far enough
    ok = runs.groupby(VARIANT)["outcome"].apply(lambda s: (s == "overtake").mean())
    assert ok["fast leader"] == 0.0 and ok["slow leader"] > 0.0
    paired = pd.read_csv(out / "paired.csv")
    assert list(paired["reference"]) == ["slow leader"] and list(paired["compared"]) == ["fast leader"]
    comparison = pd.read_csv(out / "comparison.csv")
    assert list(comparison.columns[:2]) == ["runs[slow leader]", "runs[fast leader]"]
    meta = json.loads((out / "batch.json").read_text())
    assert meta["variants"] == VARIANTS and meta["pair_by"] == [VARIANT]
    # `cosim report` reads the order back from batch.json
    assert list(report(out)[VARIANT]) == ["slow leader", "fast leader"]


def test_changing_a_variant_changes_the_fingerprint(tmp_path):
    """--resume compares fingerprints: a variant with other values is another batch."""
    a = load_batch(batch_file(tmp_path)).fingerprint()
    b = load_batch(batch_file(tmp_path, variants={**VARIANTS, "fast leader": {
        "traffic.lead.speed": 18.0}})).fingerprint()
    assert a != b


@pytest.mark.parametrize("change, expected", [
    ({"pair_by": ["flows.oncoming.rate"]}, "variants and pair_by: choose one"),
    ({"variants": {}}, "variants: lists no variant"),
    ({"variants": {"a": {"flows.oncoming.rate": 10}}},
     "variants[a].flows.oncoming.rate: is varied too (vary[flows.oncoming.rate])"),
    ({"variants": {"a": {"traffic.nobody.speed": 3}}},
     "variants[a].traffic.nobody.speed: addresses nothing in the base scenario"),
    ({"variants": {"a": {"simulation.seed": 3}}}, "variants[a].simulation.seed: cannot be set"),
    ({"variants": {"a": {"traffic.lead.speed": -4}}},
     "variants[a]: the base scenario with it is invalid"),
    ({"variants": {"a": 3}}, "variants.a"),
    ({"group_by": ["variant", "traffic.lead.x"]}, "group_by[1]: 'traffic.lead.x' is not a varied path"),
])
def test_a_bad_variant_is_named_with_the_file_and_the_path(tmp_path, change, expected):
    f = batch_file(tmp_path, **change)
    with pytest.raises(InputError) as e:
        load_batch(f)
    assert any(p.startswith(f"{f}: ") and expected in p for p in e.value.problems), e.value.problems


def test_the_scenario_problem_of_an_invalid_variant_is_shown_too(tmp_path):
    f = batch_file(tmp_path, variants={"a": {"traffic.lead.speed": -4}})
    with pytest.raises(InputError) as e:
        load_batch(f)
    assert any("with variant a" in p and "traffic[0].speed" in p for p in e.value.problems), \
        e.value.problems


def test_group_by_may_name_the_variant_and_a_varied_path(tmp_path):
    b = load_batch(batch_file(tmp_path, group_by=["variant", "traffic.oncoming_car.x"]))
    assert b.group_by == ["variant", "traffic.oncoming_car.x"]


def test_a_search_file_refuses_variants(tmp_path):
    from cosim.search.search_file import load_search

    H.write_base(tmp_path)
    f = H.write_batch(tmp_path, {"scenario": "base.yaml", "runs": 5, "vary": VARY,
                                 "objective": {"minimise": "min_ttc_s"}, "variants": VARIANTS},
                      name="s.yaml")
    with pytest.raises(InputError) as e:
        load_search(f)
    assert any("variants: a search drives one configuration" in p for p in e.value.problems)
