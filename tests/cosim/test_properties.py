"""Property-based robustness: random valid scenarios never raise, always write a complete
summary with one of the documented outcomes (docs/formats.md "Summary keys"), and every
collision is one the referee saw.

A bounded run here (CI); `COSIM_HYPOTHESIS_EXAMPLES=500 pytest tests/cosim/test_properties.py`
for a soak."""
import json
import os

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cosim.keys import SUMMARY_KEYS
from cosim.runner import run_scenario
from cosim.scenario import parse_scenario

OUTCOMES = {"overtake", "no_overtake", "aborted", "collision", "off_road", "error"}
EXAMPLES = int(os.environ.get("COSIM_HYPOTHESIS_EXAMPLES", "12"))


@st.composite
def scenarios(draw):
    layout = draw(st.sampled_from(["two_way", "one_way"]))
    ego_speed = draw(st.floats(10.0, 25.0))
    traffic = []
    if draw(st.booleans()):
        traffic.append({"id": "lead", "lane": "ego", "x": 100 + draw(st.floats(15.0, 150.0)),
                        "speed": draw(st.floats(5.0, 22.0)),
                        "driver": draw(st.sampled_from(["constant", "sumo"]))})
    if draw(st.booleans()):
        left_x = draw(st.floats(300.0, 1500.0))
        traffic.append({"id": "other", "lane": "left", "x": left_x, "speed": draw(st.floats(5.0, 25.0)),
                        "driver": draw(st.sampled_from(["constant", "sumo"]))})
    flows = []
    if draw(st.booleans()):
        flows.append({"id": "stream", "lane": "left", "rate": draw(st.floats(0.0, 900.0)),
                      "speed": {"mean": draw(st.floats(12.0, 24.0)), "std": draw(st.floats(0.0, 2.0))},
                      "driver": "sumo"})
    return {
        "name": "prop",
        "road": {"layout": layout, "length": 2000.0, "lane_width": draw(st.sampled_from([3.25, 3.5, 3.75])),
                 "speed_limit": 25.0},
        "simulation": {"duration": 12.0, "step": 0.05, "seed": draw(st.integers(0, 10_000))},
        "ego": {"x": 100.0, "speed": ego_speed, "set_speed": draw(st.floats(ego_speed, 25.0))},
        "planner": {"replan_period": draw(st.sampled_from([1.0, 2.0, None]))},
        "traffic": traffic,
        "flows": flows,
    }


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                        HealthCheck.function_scoped_fixture])
@given(data=scenarios())
def test_random_valid_scenarios_run_to_a_complete_summary(data, tmp_path_factory):
    s = parse_scenario(data, "<hypothesis>")
    out = tmp_path_factory.mktemp("run")
    summary = run_scenario(s, out)
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk == summary
    assert set(SUMMARY_KEYS) <= set(summary)
    assert summary["outcome"] in OUTCOMES
    assert summary["outcome"] != "error", summary["error"]
    if summary["outcome"] == "collision":
        assert summary["collisions"] >= 1 and summary["min_gap_m"] == 0.0, summary
    for f in ("trace.csv", "plans.csv", "traffic.csv"):
        assert (out / f).stat().st_size > 0
