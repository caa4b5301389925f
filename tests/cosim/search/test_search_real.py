"""cosim search with SUMO: a short search of the bundled braking-leader family
(scenarios/search_braking_leader.yaml), and `cosim run worst/rank_01.yaml` reproducing, bit for
bit, the objective the search reported."""
from __future__ import annotations

import json

import pandas as pd
import yaml

from cosim.cli import main
from tests.conftest import SCENARIOS


def test_search_and_its_worst_run_reproduced(tmp_path, capsys):
    spec = yaml.safe_load((SCENARIOS / "search_braking_leader.yaml").read_text())
    spec.update(runs=4, scenario=str(SCENARIOS / spec["scenario"]), worst=2)
    f = tmp_path / "search.yaml"
    f.write_text(yaml.safe_dump(spec))
    out = tmp_path / "s"
    assert main(["search", str(f), "--out", str(out), "--workers", "2"]) == 0
    printed = capsys.readouterr().out
    assert "4 of 4 runs" in printed and "worst/rank_01.yaml" in printed
    trials = pd.read_parquet(out / "trials.parquet")
    assert len(trials) == 4 and (trials["error"] == "").all()
    worst = pd.read_csv(out / "worst.csv")
    assert list(worst["rank"]) == [1, 2] and worst["min_ttc_s"][0] == trials["min_ttc_s"].min()
    # the worst run alone, from its file: the same objective, to the bit
    assert main(["run", str(out / "worst" / "rank_01.yaml"), "--out", str(tmp_path / "r")]) == 0
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    row = trials.loc[trials["run"] == worst["run"][0]].iloc[0]
    assert summary["min_ttc_s"] == row["min_ttc_s"] and summary["outcome"] == row["outcome"]
    assert summary["seed"] == row["seed"]
    assert (out / "plots" / "failure_region.png").is_file()
