"""`cosim report` tables for people and programs: units in the headers, rounding per column,
--columns, --bins for a continuous --by, --format json|parquet, --output, and --plot
following --by with one curve per driver."""
import json

import pandas as pd
import pytest

import tests.batch_helpers as H
from cosim.batch.runner import run_batch
from cosim.batch.table_format import decimals, header, humanised, latex, markdown
from cosim.cli import main


@pytest.fixture(scope="module")
def batch_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("report")
    H.write_base(d)
    f = H.write_batch(d, {"scenario": "base.yaml", "runs": 40, "seed": 3, "vary": {
        "ego.driver": {"choice": ["planner", "sumo"]},
        "traffic.lead.speed": {"uniform": [12, 18]},
        "traffic.oncoming_car.x": {"uniform": [400, 2600]}}, "group_by": ["ego.driver"]})
    run_batch(f, d / "out", workers=1, run_fn=H.fake_run, progress=False)
    return d / "out"


@pytest.mark.parametrize("key, text", [
    ("min_ttc_s_p05", "min TTC p05 (s)"), ("mean_time_in_left_lane_s", "mean time in left lane (s)"),
    ("plan_ms_median", "plan time median (ms)"), ("success_ci_low", "success CI low"),
    ("max_abs_lat_accel_mps2_p95", "max abs. lateral accel. p95 (m/s²)"),
    ("max_speed_mps_max", "max speed max (m/s)"), ("success_rate[sumo]", "success rate [sumo]"),
    ("traffic.lead.speed", "traffic.lead.speed"), ("runs", "runs")])
def test_headers_with_units(key, text):
    assert header(key) == text


def test_rounding_per_column():
    df = pd.DataFrame({"runs": [7], "success_rate": [2 / 3], "min_ttc_s_p05": [1.234567],
                       "max_abs_steer_rad_p95": [0.0123456], "plan_ms_median": [3.14159],
                       "traffic.lead.speed": [13.456789]})
    row = humanised(df).iloc[0].tolist()
    assert row == ["7", "0.667", "1.23", "0.0123", "3.14", "13.46"]
    assert decimals("success_rate[planner]") == 3 and decimals("runs") is None


def test_markdown_and_latex_writers():
    df = pd.DataFrame({"ego.driver": ["planner", "sumo"], "runs": [3, 4],
                       "min_ttc_s_p05": [1.5, float("nan")]})
    md = markdown(df).splitlines()
    assert md[0].split("|")[1:4] == [" ego.driver   ", "   runs ", "   min TTC p05 (s) "]
    assert md[1].startswith("|:") and md[1].endswith(":|")      # text left, numbers right
    assert md[3].rstrip().endswith("|                   |")      # NaN: an empty cell
    tex = latex(df)
    assert r"\begin{tabular}{lrr}" in tex and r"\toprule" in tex
    assert r"ego.driver & runs & min TTC p05 (s) \\" in tex


def test_report_default_columns_and_choice(batch_dir, capsys):
    assert main(["report", str(batch_dir)]) == 0
    out = capsys.readouterr().out
    head = [c.strip() for c in out.splitlines()[0].strip("|").split("|")]
    assert head[:3] == ["ego.driver", "runs", "success rate"] and "min TTC p05 (s)" in head
    assert "n overtake" not in head and len(head) <= 12
    assert main(["report", str(batch_dir), "--columns", "runs,collision_rate",
                 "--columns", "mean_min_gap_m"]) == 0
    head = [c.strip() for c in capsys.readouterr().out.splitlines()[0].strip("|").split("|")]
    assert head == ["ego.driver", "runs", "collision rate", "mean min gap (m)"]
    assert main(["report", str(batch_dir), "--columns", "runs,nope"]) == 2
    err = capsys.readouterr().err
    assert "--columns nope: not a column of this table" in err and "success_rate" in err
    # a per-run key names the statistics the table has of it; the known columns come once
    assert main(["report", str(batch_dir), "--columns", "min_ttc_s,min_gap_m"]) == 2
    err = capsys.readouterr().err
    assert ("--columns min_ttc_s: not a column of this table (did you mean min_ttc_s_p05, "
            "min_ttc_s_p50?)") in err
    assert "--columns min_gap_m: not a column of this table (did you mean mean_min_gap_m?)" in err
    assert err.count("success_rate") == 1


def test_columns_choose_the_metrics_of_the_comparison_too(batch_dir, capsys):
    assert main(["report", str(batch_dir), "--columns", "runs,collision_rate", "--format", "csv"]) == 0
    summary, comparison = capsys.readouterr().out.strip().split("\n\n")[:2]
    assert comparison.splitlines()[0] == ("runs[planner],runs[sumo],"
                                          "collision_rate[planner],collision_rate[sumo]")
    # a column that is not a metric of the comparison: no comparison table
    assert main(["report", str(batch_dir), "--columns", "mean_min_gap_m", "--format", "csv"]) == 0
    assert "[planner]" not in capsys.readouterr().out
    assert main(["report", str(batch_dir), "--columns", "all", "--format", "csv"]) == 0
    assert "min_ttc_s_p50[sumo]" in capsys.readouterr().out


def test_continuous_by_is_binned_and_says_so(batch_dir, capsys):
    assert main(["report", str(batch_dir), "--by", "traffic.lead.speed", "--format", "csv"]) == 0
    cap = capsys.readouterr()
    assert "note: traffic.lead.speed: 40 distinct values, grouped into 8 equal-width intervals" in cap.err
    rows = pd.read_csv(pd.io.common.StringIO(cap.out))
    assert len(rows) == 8 and rows["runs"].sum() == 40
    assert main(["report", str(batch_dir), "--by", "traffic.lead.speed", "--bins", "3",
                 "--format", "csv"]) == 0
    assert len(pd.read_csv(pd.io.common.StringIO(capsys.readouterr().out))) == 3
    assert main(["report", str(batch_dir), "--by", "traffic.lead.speed", "--bins", "0",
                 "--format", "csv"]) == 0
    cap = capsys.readouterr()
    assert len(pd.read_csv(pd.io.common.StringIO(cap.out))) == 40 and "note" not in cap.err
    assert main(["report", str(batch_dir), "--by", "traffic.lead.speed", "--bins", "-1"]) == 2


def test_json_and_parquet_keep_the_keys(batch_dir, tmp_path, capsys):
    assert main(["report", str(batch_dir), "--format", "json"]) == 0
    rows = json.loads(capsys.readouterr().out.split("\n]\n")[0] + "\n]")
    assert [r["ego.driver"] for r in rows] == ["planner", "sumo"] and "success_ci_low" in rows[0]
    assert main(["report", str(batch_dir), "--format", "parquet"]) == 2
    assert "needs --output" in capsys.readouterr().err
    out = tmp_path / "t.parquet"
    assert main(["report", str(batch_dir), "--format", "parquet", "--output", str(out)]) == 0
    t = pd.read_parquet(out)
    assert list(t["ego.driver"]) == ["planner", "sumo"] and t["runs"].sum() == 40
    assert "min_ttc_s_p05" in t.columns
    comparison = pd.read_parquet(tmp_path / "t-comparison.parquet")
    assert "success_rate[planner]" in comparison.columns


def test_summary_csv_is_rounded_not_full_precision(batch_dir):
    text = (batch_dir / "summary.csv").read_text()
    cells = [c for line in text.splitlines()[1:] for c in line.split(",")]
    numbers = [c for c in cells if c.replace(".", "").replace("-", "").replace("e", "").isdigit()]
    assert numbers and all(len(c.lstrip("-").replace(".", "").lstrip("0")) <= 6 for c in numbers if "e" not in c)


def test_plot_follows_by_and_splits_drivers(batch_dir, capsys):
    plots = batch_dir / "plots"
    assert main(["report", str(batch_dir), "--by", "traffic.lead.speed", "--plot"]) == 0
    names = sorted(p.name for p in plots.glob("*.png"))
    assert names == ["compare_drivers_vs_traffic.lead.speed.png", "distributions.png"]
