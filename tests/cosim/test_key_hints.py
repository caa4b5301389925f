"""'Did you mean' for unknown keys (cosim/key_hints.py): the allowed keys come from the model at
the key's place (nested models, list items, union branches, aliases), and only a close one is
named."""
from cosim.batch.batch_file import _BatchModel
from cosim.key_hints import did_you_mean, keys_at
from cosim.scenario import Scenario


def test_the_keys_at_a_place_are_its_models():
    assert "driver" in keys_at(Scenario, ("ego", "drivr")) and "x" in keys_at(Scenario, ("ego", "q"))
    assert "lane_changes" in keys_at(Scenario, ("traffic", 0, "sped"))          # a list's item
    assert keys_at(Scenario, ("flows", 0, "speed", "SpeedDist", "sd")) == ["mean", "std"]  # a union
    assert "class" in keys_at(Scenario, ("planner", "klass"))                      # an alias
    assert "runs" in keys_at(_BatchModel, ("runz",))


def test_only_a_close_key_is_named():
    assert did_you_mean(Scenario, ("ego", "drivr")) == " (did you mean 'driver'?)"
    assert did_you_mean(Scenario, ("planner", "klass")) == " (did you mean 'class'?)"
    assert did_you_mean(Scenario, ("raod",)) == " (did you mean 'road'?)"
    assert did_you_mean(Scenario, ("colour",)) == ""
    assert did_you_mean(Scenario, ("ego", "zzzz")) == ""
    assert did_you_mean(None, ("ego", "drivr")) == ""
    assert did_you_mean(Scenario, ("nowhere", "at_all")) == ""     # a place no model has
