import math

import pandas as pd
import pytest

from cosim.batch.tables import (
    SUMMARY_COLUMNS,
    error_row,
    read_runs,
    result_row,
    runs_table,
    summarise,
    to_latex,
    to_markdown,
    wilson_interval,
    write_runs,
)
from cosim.keys import SUMMARY_KEYS
from tests.conftest import ROOT


@pytest.mark.parametrize("k,n,lo,hi", [
    (0, 10, 0.0, 0.2775),       # z^2/(n+z^2)
    (5, 10, 0.2366, 0.7634),
    (10, 10, 0.7225, 1.0),
    (81, 263, 0.2553, 0.3662),  # Newcombe (1998), Stat Med 17:857, table I
    (15, 148, 0.0624, 0.1605),  # idem
    (0, 20, 0.0, 0.1611),       # idem
    (1, 29, 0.0061, 0.1718),    # idem
])
def test_wilson_known_values(k, n, lo, hi):
    a, b = wilson_interval(k, n)
    assert a == pytest.approx(lo, abs=6e-5)
    assert b == pytest.approx(hi, abs=6e-5)


def test_wilson_edges():
    assert all(math.isnan(v) for v in wilson_interval(0, 0))
    lo, hi = wilson_interval(3, 7)
    assert 0 < lo < 3 / 7 < hi < 1
    with pytest.raises(ValueError):
        wilson_interval(8, 7)


def _rows():
    rows = []
    outcomes = ["overtake", "overtake", "no_overtake", "collision", "overtake", "error"]
    for i, o in enumerate(outcomes):
        if o == "error":
            rows.append(error_row(i, 100 + i, {"ego.set_speed": 22}, "boom", "s"))
            continue
        s = {k: 0 for k in SUMMARY_KEYS}
        s.update(scenario="s", outcome=o, collisions=int(o == "collision"), min_ttc_s=(None if i == 0 else float(i)),
                 time_in_left_lane_s=float(i), plan_ms_median=2.0 + i, seed=100 + i)
        rows.append(result_row(i, 100 + i, {"ego.set_speed": 20 if i < 3 else 22}, s))
    return rows


def test_runs_table_columns_and_order():
    rows = _rows()
    df = runs_table(list(reversed(rows)), ["ego.set_speed"])
    assert list(df["run"]) == list(range(6))
    assert list(df.columns[:3]) == ["run", "seed", "ego.set_speed"]
    assert df.columns[-1] == "error"
    for k in SUMMARY_KEYS:
        assert k in df.columns
    assert df.loc[5, "error"] == "boom" and df.loc[0, "error"] == ""
    assert df.loc[5, "outcome"] == "error"


def test_summary_per_group():
    df = runs_table(_rows(), ["ego.set_speed"])
    s = summarise(df, ["ego.set_speed"])
    assert list(s.columns[:1 + len(SUMMARY_COLUMNS)]) == ["ego.set_speed", *SUMMARY_COLUMNS]
    g20 = s[s["ego.set_speed"] == 20].iloc[0]
    g22 = s[s["ego.set_speed"] == 22].iloc[0]
    assert g20["runs"] == 3 and g22["runs"] == 3
    assert g20["success_rate"] == pytest.approx(2 / 3)
    assert (g20["success_ci_low"], g20["success_ci_high"]) == pytest.approx(wilson_interval(2, 3))
    assert g22["collision_rate"] == pytest.approx(1 / 3)
    assert g22["errors"] == 1 and g22["n_error"] == 1 and g22["n_overtake"] == 1
    assert g20["mean_time_in_left_lane_s"] == pytest.approx(1.0)
    # min_ttc p05 of [1, 2] (run 0 had none)
    assert g20["min_ttc_s_p05"] == pytest.approx(1.05)
    assert g20["plan_ms_median"] == pytest.approx(3.0)
    one = summarise(df)
    assert len(one) == 1 and one.iloc[0]["runs"] == 6
    assert one.iloc[0]["success_rate"] == pytest.approx(0.5)


def test_formats_and_round_trip(tmp_path):
    df = runs_table(_rows(), ["ego.set_speed"])
    write_runs(df, tmp_path)
    back = read_runs(tmp_path)
    pd.testing.assert_frame_equal(back, df, check_dtype=False)
    (tmp_path / "runs.parquet").unlink()
    back = read_runs(tmp_path)   # from the csv
    assert list(back["outcome"]) == list(df["outcome"]) and list(back["error"]) == list(df["error"])
    s = summarise(df, ["ego.set_speed"])
    md = to_markdown(s)
    assert md.splitlines()[0].startswith("| ego.set_speed") and "success_rate" in md
    assert len(md.splitlines()) == 4
    tex = to_latex(s)
    assert r"ego.set\_speed" in tex and r"\begin{tabular}" in tex


def test_continuous_group_column_is_binned():
    rows = []
    for i in range(40):
        s = {k: 0 for k in SUMMARY_KEYS}
        s.update(scenario="s", outcome="overtake" if i < 20 else "no_overtake", seed=i)
        rows.append(result_row(i, i, {"traffic.lead.speed": 12 + i * 0.15, "ego.set_speed": 20 + i % 2}, s))
    df = runs_table(rows, ["traffic.lead.speed", "ego.set_speed"])
    s = summarise(df, ["traffic.lead.speed"])
    assert len(s) == 8 and s["runs"].sum() == 40
    assert s["traffic.lead.speed"].iloc[0] == "[12, 12.73]"
    assert s["success_rate"].iloc[0] == 1.0 and s["success_rate"].iloc[-1] == 0.0
    # discrete columns stay one group per value
    s2 = summarise(df, ["ego.set_speed"])
    assert list(s2["ego.set_speed"]) == [20, 21]


def _reasons_table(reasons):
    rows = [result_row(i, i, {"g": "a"}, {"scenario": "s", "outcome": "no_overtake",
                                           "no_overtake_reason": r}) for i, r in enumerate(reasons)]
    return runs_table(rows, ["g"])


def test_group_no_overtake_reason_is_the_most_frequent_ties_the_earliest_run():
    def reason(codes):
        return summarise(_reasons_table(codes), ["g"]).iloc[0]["no_overtake_reason"]
    assert reason(["b", "a", "a"]) == "a"
    assert reason(["occupancy", "unsafe"]) == "occupancy"
    assert reason(["unsafe", "occupancy"]) == "unsafe"


def test_group_no_overtake_reason_does_not_depend_on_string_hashing():
    import os
    import subprocess
    import sys
    code = ("from tests.cosim.batch.test_tables import _reasons_table; "
            "from cosim.batch.tables import summarise; "
            "print(summarise(_reasons_table(['unsafe', 'occupancy', 'slow_ego', 'qp_infeasible']),"
            " ['g']).iloc[0]['no_overtake_reason'])")
    seen = set()
    for seed in ("0", "1", "2", "3"):
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                             env={**os.environ, "PYTHONHASHSEED": seed}, cwd=ROOT)
        seen.add(out.stdout.strip())
    assert seen == {"unsafe"}


@pytest.mark.parametrize("k,n,hi", [
    (0, 90, 0.0327),       # 1 - 0.05 ** (1 / 90): what "0 collisions in 90 runs" can claim
    (0, 300, 0.00994),     # 1 - 0.05 ** (1 / 300)
    (0, 1, 0.95),
    (4, 40, 0.2144),       # one-sided exact (Clopper-Pearson) 95 % bound
    (40, 40, 1.0),
])
def test_collision_upper_bound_known_values(k, n, hi):
    from cosim.batch.tables import upper_bound
    assert upper_bound(k, n) == pytest.approx(hi, abs=6e-5)
    if k == 0:
        assert upper_bound(k, n) == pytest.approx(1 - 0.05 ** (1 / n), rel=1e-9)


def test_collision_upper_bound_is_scipys_binomtest():
    """The beta-quantile form against scipy.stats.binomtest's root-finding of the same bound."""
    from scipy.stats import binomtest

    from cosim.batch.tables import upper_bound
    for n in (1, 7, 90, 300, 2000):
        for k in sorted({0, 1, n // 3, n - 1}):
            ref = binomtest(k, n, alternative="less").proportion_ci(0.95, "exact").high
            assert upper_bound(k, n) == pytest.approx(ref, rel=1e-8)
            ref99 = binomtest(k, n, alternative="less").proportion_ci(0.99, "exact").high
            assert upper_bound(k, n, 0.99) == pytest.approx(ref99, rel=1e-8)


def test_summary_has_collision_upper_bound():
    s = summarise(runs_table(_rows(), ["ego.set_speed"]), ["ego.set_speed"])
    # group 20: runs 0-2, no collision in 3 runs; group 22: one collision (run 3) in 3 runs
    g20, g22 = s.iloc[0], s.iloc[1]
    assert g20["collision_rate"] == 0 and g20["collision_rate_ci_high"] == pytest.approx(1 - 0.05 ** (1 / 3))
    assert g22["collision_rate_ci_high"] > g22["collision_rate"] > 0
    assert list(s.columns).index("collision_rate_ci_high") == list(s.columns).index("collision_rate") + 1


def test_summary_counts_the_runs_per_collision_kind():
    from cosim.collision_kind import KINDS
    from cosim.keys import SAFETY_KEYS
    rows = []
    kinds = ["head_on", None, "struck_from_behind", "head_on", None]
    for i, kind in enumerate(kinds):
        s = {k: None for k in SUMMARY_KEYS + SAFETY_KEYS}
        s.update(scenario="s", outcome="collision" if kind else "overtake",
                 collisions=int(kind is not None), collision_kind=kind, seed=i)
        rows.append(result_row(i, i, {"ego.set_speed": 20 if i < 3 else 22}, s))
    rows.append(error_row(5, 5, {"ego.set_speed": 22}, "boom", "s"))
    df = runs_table(rows, ["ego.set_speed"])
    s = summarise(df, ["ego.set_speed"]).set_index("ego.set_speed")
    assert [s.loc[20, f"n_collision_{k}"] for k in KINDS] == [0, 1, 1, 0, 0]
    assert [s.loc[22, f"n_collision_{k}"] for k in KINDS] == [0, 0, 1, 0, 0]
    assert (s["n_collision"] == [2, 1]).all()
    # the runs table of a batch directory written before the kinds existed: no such columns
    old = summarise(df.drop(columns=["collision_kind"]))
    assert not [c for c in old.columns if c.startswith("n_collision_")]
