"""The failure probability beyond plain Monte Carlo (cosim/search/rare_event.py, `cosim
estimate`): on the synthetic family of tests/search_helpers.py, whose failure probability is
1e-3 exactly, the estimate's interval holds it, and it says what it saved against plain
sampling."""
from __future__ import annotations

import json

import numpy as np
import pytest

import tests.search_helpers as S
from cosim.batch.tables import upper_bound
from cosim.cli import main
from cosim.errors import InputError
from cosim.search.estimate import run_estimate
from cosim.search.rare_event import estimate, fit_proposal
from cosim.search.runner import run_search


def _failed(u: np.ndarray) -> np.ndarray:
    return np.hypot(u[:, 0] - S.CENTRE[0], u[:, 1] - S.CENTRE[1]) < S.RADIUS


def test_the_estimator_is_honest_over_many_seeds():
    # kernels placed near (not on) the failure disk, as a search leaves them
    q = fit_proposal(np.array([[0.79, 0.318], [0.805, 0.31], [0.82, 0.28]]))
    inside, ps = 0, []
    for seed in range(40):
        u = q.sample(600, np.random.default_rng(seed))
        e = estimate(_failed(u), 1.0 / q.density(u), q.defensive)
        inside += e.ci_low <= S.P_FAIL <= e.ci_high
        ps.append(e.p)
        assert e.interval == "normal" and e.failures >= 10
    assert inside >= 35                        # a 95 % interval: about 38 of 40
    assert np.mean(ps) == pytest.approx(S.P_FAIL, rel=0.03)     # unbiased


def test_the_proposal_is_a_density_on_the_unit_cube():
    q = fit_proposal(np.array([[0.1, 0.9], [0.95, 0.05]]))
    g = (np.arange(200) + 0.5) / 200
    grid = np.array(np.meshgrid(g, g)).reshape(2, -1).T
    assert q.density(grid).mean() == pytest.approx(1.0, rel=1e-3)
    assert (q.density(grid) >= q.defensive).all()


def test_few_failures_give_the_defensive_bound_not_a_normal_interval():
    q = fit_proposal(np.array([[0.2, 0.2]]))            # far from the failures
    u = q.sample(300, np.random.default_rng(1))
    e = estimate(_failed(u), 1.0 / q.density(u), q.defensive)
    assert e.failures < 10 and e.interval == "defensive bound"
    assert e.ci_low == 0 and e.ci_high == pytest.approx(upper_bound(e.failures, 300) / q.defensive)
    assert e.ci_high >= S.P_FAIL


@pytest.fixture(scope="module")
def searched(tmp_path_factory):
    d = tmp_path_factory.mktemp("search")
    f = S.write_search(d, runs=60)
    run_search(f, d / "o", workers=2, run_fn=S.synthetic_run, progress=False, plots=False)
    return d / "o"


def test_estimate_around_the_search_holds_the_known_probability(searched):
    meta = run_estimate(searched, 1500, workers=2, run_fn=S.synthetic_run, progress=False)
    e = meta["estimate"]
    assert meta["status"] == "complete" and meta["runs_done"] == 1500 and e["interval"] == "normal"
    assert e["ci_low"] <= S.P_FAIL <= e["ci_high"]
    assert e["ci_high"] - e["ci_low"] < 0.5 * S.P_FAIL
    # plain sampling needs p (1 - p) / se^2 runs for the same precision: ~1e5 here
    assert e["plain_runs"] == pytest.approx(e["p"] * (1 - e["p"]) / e["se"] ** 2)
    assert e["runs_saved"] == pytest.approx(e["plain_runs"] - 1500 - 60) and e["runs_saved"] > 50_000
    out = searched / "estimate"
    saved = json.loads((out / "estimate.json").read_text())
    assert saved["estimate"] == e and saved["search_runs"] == 60
    assert "defensive" in saved["proposal"] and (out / "runs.parquet").is_file()
    import pandas as pd
    runs = pd.read_parquet(out / "runs.parquet")
    assert len(runs) == 1500 and {"weight", "failed"} <= set(runs.columns)
    assert (runs["failed"] == (runs["outcome"] == "collision")).all()
    assert np.mean(runs["weight"] * runs["failed"]) == pytest.approx(e["p"])
    # the same draws again: the same estimate (resumed, nothing left to run)
    again = run_estimate(searched, 1500, workers=1, run_fn=S.synthetic_run, progress=False, resume=True)
    assert again["estimate"] == e


def test_estimate_with_a_threshold_and_its_checks(searched, tmp_path, capsys):
    meta = run_estimate(searched, 200, tmp_path / "b", below=1.5, workers=2, run_fn=S.synthetic_run,
                        progress=False)
    assert meta["failure"] == "collision or min_ttc_s < 1.5" and meta["centred_on"].endswith("failures of the search")
    with pytest.raises(InputError, match="--runs: must be >= 2"):
        run_estimate(searched, 1, tmp_path / "c", run_fn=S.synthetic_run)
    assert main(["estimate", str(tmp_path), "--runs", "10", "--out", str(tmp_path / "d")]) == 2
    assert "not a search directory" in capsys.readouterr().err
    # the search minimises min_ttc_s: a failure is a value below a threshold, not above
    assert main(["estimate", str(searched), "--runs", "10", "--above", "1.5", "--out", str(tmp_path / "e")]) == 2
    err = capsys.readouterr().err
    assert "--above: the search minimises min_ttc_s" in err and "give --below" in err and "Traceback" not in err
    assert not (tmp_path / "e").exists()
