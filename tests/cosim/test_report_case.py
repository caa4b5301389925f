"""The report's own §5 case (scenarios/report_section5.yaml) lands in the report's ranges
(Figs. 17-24): speed 19.44-19.49 m/s (Fig. 20), |acceleration| <= 0.03 m/s^2 (Figs. 18, 23),
|steering| <= 0.01 rad (Figs. 19, 24), a manoeuvre about 600 m long (Figs. 17, 22), for the
single (§5.1) and the multiple re-optimisation (§5.2)."""
import pandas as pd
import pytest
import yaml

from cosim.runner import run_scenario
from cosim.scenario import parse_scenario
from tests.conftest import SCENARIOS


@pytest.mark.parametrize("replan_period", [2, None], ids=["5.2-multiple", "5.1-single"])
def test_the_report_case_lands_in_the_reports_ranges(tmp_path, replan_period):
    d = yaml.safe_load((SCENARIOS / "report_section5.yaml").read_text())
    d["planner"]["replan_period"] = replan_period
    s = run_scenario(parse_scenario(d, "report_section5.yaml"), tmp_path)
    tr = pd.read_csv(tmp_path / "trace.csv")
    assert s["outcome"] == "overtake" and s["overtakes"] == 1 and s["collisions"] == 0
    assert s["plan_failures"] == 0
    assert tr.vx.min() >= 19.44 and tr.vx.max() <= 19.49                 # Fig. 20
    assert tr.accel_cmd.abs().max() <= 0.03                              # Figs. 18, 23
    assert tr.steer_cmd.abs().max() <= 0.01                              # Figs. 19, 24
    # the manoeuvre: from the plan at t = 0 until the footprint is back in the own lane (the
    # mode goes back to cruise), about 600 m (the report's figures span x 0-600 m, t 0-30 s)
    ov = tr[tr["mode"] == "overtake"]
    assert ov.t.iloc[0] == 0.0 and (tr.loc[ov.index[-1] + 1:, "mode"] == "cruise").all()
    assert tr.y[ov.index[-1] + 1] + 1.87 / 2 <= 0.05        # its footprint is back in its lane
    assert 500.0 <= ov.x.iloc[-1] - ov.x.iloc[0] <= 700.0
    assert 26.0 <= ov.t.iloc[-1] <= 34.0
    # it did go to the other lane (Figs. 17, 22: the centre of the left lane) and came back
    assert tr.y.max() == pytest.approx(1.75, abs=0.1)
    assert tr.y.iloc[-1] == pytest.approx(-1.75, abs=0.05)
