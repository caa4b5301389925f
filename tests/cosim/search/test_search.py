"""cosim search: the search file's checks, determinism, --resume, the worst runs and their files,
on the synthetic family of tests/search_helpers.py (a cheap run function, no SUMO); the real
closed loop in tests/cosim/search/test_search_real.py."""
from __future__ import annotations

import json
import math

import pandas as pd
import pytest
import yaml

import tests.search_helpers as S
from cosim.cli import main
from cosim.errors import InputError
from cosim.search import objective
from cosim.search.runner import run_search
from cosim.search.search_file import load_search

VALUES = ["run", "seed", *S.VARY, "min_ttc_s", "outcome"]


def _search(tmp_path, name="o", **kw):
    opts = {"workers": 2, "run_fn": S.synthetic_run, "progress": False}
    opts.update({k: kw.pop(k) for k in list(kw) if k in ("workers", "stop_after", "resume", "force", "plots",
                                                           "figure_format")})
    f = S.write_search(tmp_path, **kw)
    return run_search(f, tmp_path / name, **opts)


# ------------------------------------------------------------------------------- the file

def test_the_severity_of_a_collision_is_an_objective(tmp_path):
    # collision_rel_speed_mps, with `missing` for the runs without a collision: the search
    # looks for the hardest impact
    f = S.write_search(tmp_path)
    data = yaml.safe_load(f.read_text())
    data["objective"] = {"maximise": "collision_rel_speed_mps", "missing": 0.0}
    f.write_text(yaml.safe_dump(data))
    spec = load_search(f)
    assert (spec.objective, spec.sense) == ("collision_rel_speed_mps", "maximise")


@pytest.mark.parametrize("change,message", [
    ({"objective": None}, "search.yaml: objective: required: {minimise: KEY}"),
    ({"objective": {"minimise": "outcome"}}, "objective.minimise: 'outcome' is not a number"),
    ({"objective": {"minimise": "min_tc_s"}}, "objective.minimise: 'min_tc_s' is not a summary key"),
    ({"objective": {"minimise": "min_ttc_s", "maximise": "max_speed_mps"}},
     "objective: give exactly one of minimise or maximise (got minimise and maximise)"),
    ({"objective": {"missing": 1.0}}, "objective: give exactly one of minimise or maximise (got neither)"),
    ({"paired": ["traffic.lead.speed"]}, "paired: a search's runs are not a grid"),
    ({"objective": {"maximise": "outcome"}}, "objective.maximise: 'outcome' is not a number"),
    ({"objective": {"maximise": "collision_kind"}},
     "objective.maximise: 'collision_kind' is not a number"),
    ({"objective": {"maximise": "min_ttc_s", "most": 1}}, "objective.most: unknown key"),
    ({"objective": {"maximise": "min_ttc_s", "mising": 1.0}},
     "objective.mising: unknown key (did you mean 'missing'?)"),
    ({"sampler": "bayes"}, "search.yaml: sampler:"),
    ({"sampling": "lhs"}, "search.yaml: sampling: a search chooses its runs with `sampler`"),
    ({"runs": None}, "search.yaml: runs: required: the search's budget"),
    ({"vary": {}}, "search.yaml: vary: a search needs at least one varied path"),
    ({"vary": {"traffic.lead.sped": {"uniform": [1, 2]}}}, "search.yaml: vary[traffic.lead.sped]"),
    ({"worst": 0}, "search.yaml: worst: must be >= 1"),
])
def test_bad_search_files_name_the_file_and_the_field(tmp_path, change, message, capsys):
    f = S.write_search(tmp_path)
    data = yaml.safe_load(f.read_text())
    for k, v in change.items():
        if v is None:
            data.pop(k)
        else:
            data[k] = v
    f.write_text(yaml.safe_dump(data))
    with pytest.raises(InputError) as e:
        load_search(f)
    assert any(message in p for p in e.value.problems), e.value.problems
    assert main(["search", str(f), "--out", str(tmp_path / "o")]) == 2
    if "objective" in data:              # without one it is a batch file, which validates
        assert main(["validate", str(f)]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_a_good_search_file_validates(tmp_path, capsys):
    f = S.write_search(tmp_path, sampler="cmaes", worst=3)
    s = load_search(f)
    assert (s.objective, s.sampler, s.worst, s.startup_trials, s.runs) == ("min_ttc_s", "cmaes", 3, 0, 24)
    assert main(["validate", str(f)]) == 0 and "ok" in capsys.readouterr().out


# ------------------------------------------------------------------------------- ranking

def test_collisions_rank_worst_and_are_told_below_everything():
    rows = [{"run": 0, "outcome": "overtake", "min_ttc_s": 0.5},
            {"run": 1, "outcome": "collision", "min_ttc_s": 3.0},
            {"run": 2, "outcome": "collision", "min_ttc_s": None},
            {"run": 3, "outcome": "no_overtake", "min_ttc_s": None},
            {"run": 4, "outcome": "error", "min_ttc_s": None},
            {"run": 5, "outcome": "overtake", "min_ttc_s": 0.2}]
    assert [r["run"] for r in objective.ranked(rows, "min_ttc_s")] == [2, 1, 5, 0, 3]
    told = [objective.told_value(r, "min_ttc_s", None) for r in rows]
    assert told[1] < told[5] and told[2] < told[5] and told[1] > told[2]
    assert told[3] is None and told[4] is None              # told as failed: nothing to learn
    assert objective.told_value(rows[3], "min_ttc_s", 99.0) == 99.0
    # maximising: the highest values are the worst, collisions still below everything
    assert [r["run"] for r in objective.ranked(rows, "min_ttc_s", -1.0)] == [1, 2, 0, 5, 3]
    told = [objective.told_value(r, "min_ttc_s", None, -1.0) for r in rows]
    assert told[1] < told[2] < told[0] < told[5] and told[0] == -0.5
    assert objective.told_value(rows[3], "min_ttc_s", 99.0, -1.0) == -99.0


# ------------------------------------------------------------------------------- the results

def test_search_files_and_tables(tmp_path):
    res = _search(tmp_path, runs=24)
    out = tmp_path / "o"
    assert res.done == 24 and not res.interrupted
    t = pd.read_parquet(out / "trials.parquet")
    assert list(t["run"]) == list(range(24))
    assert list(t.columns[:4]) == ["run", "seed", *S.VARY] and t.columns[-1] == "error"
    assert {"generation", "rank", "min_ttc_s", "outcome"} <= set(t.columns)
    assert list(t["generation"]) == [i // 2 for i in range(24)]        # 2 workers: 2 per generation
    pd.testing.assert_frame_equal(pd.read_csv(out / "trials.csv")[VALUES], t[VALUES], check_dtype=False)
    # the worst runs, worst first, each the scenario file of its run
    worst = pd.read_csv(out / "worst.csv")
    assert list(worst["rank"]) == [1, 2, 3, 4, 5]
    assert list(worst["min_ttc_s"]) == sorted(t["min_ttc_s"])[:5]
    for r in worst.itertuples():
        text = (out / r.file).read_text()
        assert text.startswith(f"# rank {r.rank} of search")
        run = yaml.safe_load((out / "scenarios" / f"run_{r.run:05d}.yaml").read_text())
        assert yaml.safe_load(text) == run
        assert S.synthetic_run(run, "")["min_ttc_s"] == r.min_ttc_s
    assert t.loc[t["rank"] == 1, "run"].item() == worst["run"][0]
    summary = pd.read_csv(out / "summary.csv")
    assert summary["runs"].item() == 24 and "collision_rate_ci_high" in summary
    meta = json.loads((out / "search.json").read_text())
    assert meta["status"] == "complete" and meta["generation_size"] == 2 and meta["sampler"] == "tpe"
    assert meta["worst"]["run"] == worst["run"][0] and set(meta["importance"]) <= set(S.VARY)
    for png in ("plots/search_objective.png", "plots/failure_region.png"):
        assert (out / png).stat().st_size > 10_000
    # the Optuna study holds every trial, told the run's value
    from cosim.search.study import open_study
    trials = open_study(out, resume=True).get_trials()
    assert [tr.value for tr in trials] == list(t["min_ttc_s"])


def test_a_maximising_search_ranks_and_tells_the_highest_values_worst(tmp_path):
    res = _search(tmp_path, runs=16, objective={"maximise": "min_ttc_s"})
    out, t = tmp_path / "o", res.table
    worst = pd.read_csv(out / "worst.csv")
    assert list(worst["min_ttc_s"]) == sorted(t["min_ttc_s"], reverse=True)[:5]
    assert t.loc[t["rank"] == 1, "min_ttc_s"].item() == t["min_ttc_s"].max()
    meta = json.loads((out / "search.json").read_text())
    assert meta["sense"] == "maximise" and meta["worst"]["min_ttc_s"] == t["min_ttc_s"].max()
    from cosim.search.study import open_study
    assert [tr.value for tr in open_study(out, resume=True).get_trials()] == list(-t["min_ttc_s"])
    # its failure estimate: a value above a threshold
    from cosim.search.estimate import run_estimate
    e = run_estimate(out, 40, tmp_path / "e", above=8.0, workers=2, run_fn=S.synthetic_run, progress=False)
    runs = pd.read_parquet(tmp_path / "e" / "runs.parquet")
    assert e["failure"] == "collision or min_ttc_s > 8" and e["centred_on"].endswith("failures of the search")
    assert (runs["failed"] == ((runs["min_ttc_s"] > 8.0) | (runs["outcome"] == "collision"))).all()
    with pytest.raises(InputError, match="--below: the search maximises min_ttc_s"):
        run_estimate(out, 40, tmp_path / "f", below=8.0, run_fn=S.synthetic_run)
    # another sense is another search: --resume refuses it
    f = S.write_search(tmp_path, runs=16)
    with pytest.raises(InputError, match="different"):
        run_search(f, out, workers=2, run_fn=S.synthetic_run, progress=False, resume=True)


def test_same_seed_and_workers_same_trials_other_seed_others(tmp_path):
    a = _search(tmp_path / "a", runs=16, plots=False)
    b = _search(tmp_path / "b", runs=16, plots=False)
    c = _search(tmp_path / "c", runs=16, seed=4, plots=False)
    pd.testing.assert_frame_equal(a.table[VALUES], b.table[VALUES])
    assert not a.table[list(S.VARY)].equals(c.table[list(S.VARY)])


@pytest.mark.parametrize("sampler", ["tpe", "cmaes"])
def test_resume_of_an_interrupted_search_gives_the_same_trials(tmp_path, sampler):
    ref = _search(tmp_path / "ref", runs=20, sampler=sampler, plots=False)
    # stopped mid-generation: trials asked and not run, runs finished and not told
    part = _search(tmp_path / "r", runs=20, sampler=sampler, stop_after=7, plots=False)
    assert part.interrupted and part.done == 7
    assert json.loads((tmp_path / "r" / "o" / "search.json").read_text())["status"] == "interrupted"
    res = _search(tmp_path / "r", runs=20, sampler=sampler, resume=True, plots=False)
    assert res.done == 20 and res.ran == 13 and not res.interrupted
    pd.testing.assert_frame_equal(res.table[VALUES], ref.table[VALUES])
    meta = json.loads((tmp_path / "r" / "o" / "search.json").read_text())
    assert len(meta["sessions"]) == 2 and meta["status"] == "complete"


def test_resume_refuses_another_search_and_force_starts_again(tmp_path):
    _search(tmp_path, runs=6, plots=False)
    f = S.write_search(tmp_path, runs=6, sampler="random")
    with pytest.raises(InputError, match="was made by a different search"):
        run_search(f, tmp_path / "o", workers=1, run_fn=S.synthetic_run, progress=False, resume=True)
    with pytest.raises(InputError, match="not empty"):
        run_search(f, tmp_path / "o", workers=1, run_fn=S.synthetic_run, progress=False)
    res = run_search(f, tmp_path / "o", workers=1, run_fn=S.synthetic_run, progress=False, force=True)
    assert res.done == 6 and json.loads((tmp_path / "o" / "search.json").read_text())["sampler"] == "random"


def test_a_run_that_fails_is_an_error_row_not_a_lost_search(tmp_path):
    import tests.batch_helpers as H
    f = S.write_search(tmp_path, runs=6, sampler="random")
    res = run_search(f, tmp_path / "o", workers=2, run_fn=H.misbehaving_run, progress=False, plots=False)
    # misbehaving_run raises for a lead speed of 13.0 exactly: never drawn; every run is a row
    assert res.done == 6
    bad = S.write_search(tmp_path, runs=4, sampler="random",
                         vary={"traffic.lead.speed": {"uniform": [-5, -1]}})
    res = run_search(bad, tmp_path / "b", workers=1, run_fn=S.synthetic_run, progress=False, plots=False)
    assert res.done == 4 and (res.table["outcome"] == "error").all()
    assert res.table["error"].str.contains("invalid scenario").all()
    assert len(res.worst) == 0


def test_search_beats_random_sampling_on_the_synthetic_family(tmp_path):
    import tests.batch_helpers as H
    from cosim.batch.runner import run_batch
    res = _search(tmp_path, runs=60, plots=False)
    batch = H.write_batch(tmp_path, {"scenario": "base.yaml", "runs": 60, "seed": 3, "vary": S.VARY,
                                     "sampling": "random"}, name="random.yaml")
    rnd = run_batch(batch, tmp_path / "rnd", workers=2, run_fn=S.synthetic_run, progress=False)
    assert res.table["min_ttc_s"].min() < rnd.table["min_ttc_s"].min()


def test_search_on_a_dask_cluster(tmp_path):
    distributed = pytest.importorskip("distributed")
    ref = _search(tmp_path / "local", runs=8, plots=False)
    f = S.write_search(tmp_path / "dask", runs=8)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=":0") as cluster:
        res = run_search(f, tmp_path / "dask" / "o", scheduler=cluster.scheduler_address,
                         run_fn=S.synthetic_run, progress=False, plots=False)
    # two Dask workers: generations of two, as with two local workers: the same trials
    pd.testing.assert_frame_equal(res.table[VALUES], ref.table[VALUES])
    meta = json.loads((tmp_path / "dask" / "o" / "search.json").read_text())
    assert meta["engine"] == "dask" and meta["generation_size"] == 2


def test_unit_space_round_trip():
    from cosim.batch.sampling import Discrete, IntUniform, Normal, Uniform
    from cosim.search.unit_space import to_unit
    for d, u in [(Uniform(2.0, 6.0), 0.3), (Normal(10, 2), 0.9), (IntUniform(0, 9), 0.35),
                 (Discrete(("a", "b", "c")), 0.5)]:
        v = d.from_unit(u)
        assert d.from_unit(to_unit(d, v)) == v
        assert math.isclose(to_unit(d, v), u, abs_tol=0.05 if isinstance(d, (IntUniform, Discrete)) else 1e-9)


def test_search_figures_in_pdf_for_papers(tmp_path):
    res = _search(tmp_path, runs=6, figure_format="pdf")
    pdfs = sorted(p.name for p in (res.out_dir / "plots").iterdir())
    assert pdfs == ["failure_region.pdf", "search_objective.pdf"]
    assert all((res.out_dir / "plots" / p).read_bytes().startswith(b"%PDF-") for p in pdfs)
    assert {f"plots/{p}" for p in pdfs} <= set((res.out_dir / ".cosim-files").read_text().splitlines())
