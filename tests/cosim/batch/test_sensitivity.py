"""Partial rank correlation coefficients of a batch (cosim/batch/sensitivity.py, `cosim report
--sensitivity`): against the closed-form partial correlation, on known effects, and from the
command line."""
import numpy as np
import pandas as pd
import pytest
from scipy.stats import rankdata

import tests.batch_helpers as H
from cosim.batch.runner import run_batch
from cosim.batch.sensitivity import prcc, sensitivity
from cosim.cli import main


def test_prcc_is_the_partial_correlation_of_the_ranks():
    # two inputs: the textbook formula r_xy.z = (r_xy - r_xz r_yz) / sqrt((1 - r_xz^2)(1 - r_yz^2))
    rng = np.random.default_rng(1)
    x = rng.uniform(size=(300, 2))
    x[:, 1] += 0.5 * x[:, 0]                      # correlated inputs: partial differs from plain
    y = np.log1p(x[:, 0]) + 0.3 * x[:, 1] + 0.1 * rng.normal(size=300)
    coef, p = prcc(x, y)
    r = np.corrcoef(np.column_stack([rankdata(x[:, 0]), rankdata(x[:, 1]), rankdata(y)]).T)
    for i, j in ((0, 1), (1, 0)):
        expected = (r[i, 2] - r[i, j] * r[j, 2]) / np.sqrt((1 - r[i, j] ** 2) * (1 - r[j, 2] ** 2))
        assert coef[i] == pytest.approx(expected, abs=1e-12)
    assert (p < 1e-6).all()


def test_a_monotone_effect_an_opposite_one_and_none():
    rng = np.random.default_rng(2)
    x = rng.uniform(size=(400, 3))
    y = np.exp(3 * x[:, 0]) - 2 * x[:, 1] + 0.05 * rng.normal(size=400)
    coef, p = prcc(x, y)
    assert coef[0] > 0.95 and coef[1] < -0.7
    assert abs(coef[2]) < 0.15 and p[2] > 0.01          # the third input does nothing
    # an output that never changes has no coefficient, nor has a design with too few runs
    assert np.isnan(prcc(x, np.ones(400))[0]).all()
    assert np.isnan(prcc(x[:3], y[:3])[0]).all()


def test_report_sensitivity_of_a_batch(tmp_path, capsys):
    H.write_base(tmp_path)
    bf = H.write_batch(tmp_path, {
        "scenario": "base.yaml", "runs": 60, "seed": 4, "sampling": "lhs",
        "vary": {"traffic.lead.speed": {"uniform": [12, 20]},       # fake runs: success below 16.5
                 "traffic.oncoming_car.x": {"uniform": [1200, 2500]},
                 "ego.set_speed": {"choice": [20, 22, 25]}}})       # no effect in the fake runs
    res = run_batch(bf, tmp_path / "o", workers=1, run_fn=H.fake_run, progress=False)
    table = sensitivity(res.table, ["traffic.lead.speed", "traffic.oncoming_car.x", "ego.set_speed"])
    t = table.set_index("path")
    assert t.loc["traffic.lead.speed", "prcc[success]"] < -0.7
    assert t.loc["traffic.lead.speed", "p[success]"] < 1e-6
    assert abs(t.loc["ego.set_speed", "prcc[success]"]) < 0.3
    assert (t["runs"] == 60).all()
    assert main(["report", str(tmp_path / "o"), "--sensitivity", "--format", "csv",
                 "--output", str(tmp_path / "t.csv")]) == 0
    written = pd.read_csv(tmp_path / "t-sensitivity.csv")
    assert list(written["path"]) == list(table["path"])
    assert written["prcc[success]"].to_numpy() == pytest.approx(table["prcc[success]"].to_numpy(), rel=1e-5)
    capsys.readouterr()
    assert main(["report", str(tmp_path / "o"), "--sensitivity"]) == 0
    assert "| traffic.lead.speed" in capsys.readouterr().out


def test_no_numeric_varied_path_no_sensitivity(tmp_path, capsys):
    H.write_base(tmp_path)
    bf = H.write_batch(tmp_path, {"scenario": "base.yaml", "seed": 4, "sampling": "grid",
                                  "vary": {"ego.driver": {"choice": ["planner", "sumo"]}}})
    run_batch(bf, tmp_path / "o", workers=1, run_fn=H.fake_run, progress=False)
    assert main(["report", str(tmp_path / "o"), "--sensitivity"]) == 0
    assert "no sensitivity: it needs a numeric varied path" in capsys.readouterr().err


def test_two_drivers_are_never_mixed(tmp_path, capsys):
    # a paired design of 40 points, each run by both drivers: one block of coefficients per driver
    H.write_base(tmp_path)
    bf = H.write_batch(tmp_path, {
        "scenario": "base.yaml", "runs": 40, "seed": 5, "sampling": "lhs", "pair_by": ["ego.driver"],
        "vary": {"ego.driver": {"choice": ["planner", "sumo"]},
                 "traffic.lead.speed": {"uniform": [12, 20]},
                 "traffic.oncoming_car.x": {"uniform": [1200, 2500]}}})
    res = run_batch(bf, tmp_path / "o", workers=1, run_fn=H.fake_run, progress=False)
    table = sensitivity(res.table, ["ego.driver", "traffic.lead.speed", "traffic.oncoming_car.x"],
                        split="ego.driver")
    assert list(table.columns[:3]) == ["ego.driver", "path", "runs"]
    assert list(table["ego.driver"]) == ["planner", "planner", "sumo", "sumo"]
    assert (table["runs"] == 40).all()
    for driver in ("planner", "sumo"):       # each block equals the PRCC of that driver's runs alone
        alone = sensitivity(res.table[res.table["ego.driver"] == driver],
                            ["traffic.lead.speed", "traffic.oncoming_car.x"])
        block = table[table["ego.driver"] == driver].drop(columns="ego.driver").reset_index(drop=True)
        pd.testing.assert_frame_equal(block, alone)
    assert main(["report", str(tmp_path / "o"), "--sensitivity", "--format", "csv"]) == 0
    assert "\nego.driver,path,runs,prcc[success]" in capsys.readouterr().out
