import os
import signal
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"

# The tests' child processes get Ctrl-C as a terminal sends it. A suite started in the
# background by a script (`make test &`) inherits SIGINT ignored, and so would every child: the
# Ctrl-C tests would then wait for ever, since cosim leaves ignored a signal its parent ignored
# (cosim/stop_signals.py). Handled here, SIGINT is back to its default in each child.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture(autouse=True, scope="session")
def _net_cache(tmp_path_factory):
    # built networks are cached per session; keep the user's cache if CI set one
    if "COSIM_CACHE_DIR" not in os.environ:
        os.environ["COSIM_CACHE_DIR"] = str(tmp_path_factory.mktemp("cache"))
    yield


def scenario_dict(name: str = "seed_multiple_reoptimisation.yaml") -> dict:
    return yaml.safe_load((SCENARIOS / name).read_text())


def make_scenario(**blocks):
    """A small valid scenario dict with the given blocks replaced."""
    base = {
        "name": "test",
        "road": {"layout": "two_way", "length": 2000, "lane_width": 3.5, "speed_limit": 25.0},
        "simulation": {"duration": 20, "step": 0.05, "seed": 1},
        "ego": {"x": 100, "speed": 20.0, "set_speed": 20.0},
        "planner": {"enabled": False},
        "traffic": [],
    }
    base.update(blocks)
    return base
