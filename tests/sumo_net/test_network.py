"""The road networks netconvert builds match the road frame exactly (docs/cosim.md "Networks")."""
import xml.etree.ElementTree as ET

import pytest

from ego.types import RoadGeometry
from sumo_net import build_network


def lanes(path):
    root = ET.parse(path).getroot()
    out = {}
    for edge in root.iter("edge"):
        if edge.get("function") == "internal":
            continue
        for lane in edge.iter("lane"):
            pts = [tuple(map(float, p.split(","))) for p in lane.get("shape").split()]
            neigh = lane.find("neigh")
            out[lane.get("id")] = (pts, float(lane.get("width")), float(lane.get("length")),
                                   float(lane.get("speed")), None if neigh is None else neigh.get("lane"))
    return out


@pytest.mark.parametrize("width", [3.0, 3.5])
def test_two_way_lanes_centres_and_opposite_neighbours(tmp_path, width):
    net = build_network(RoadGeometry("two_way", 1234.0, width, 22.0), tmp_path)
    ls = lanes(net)
    assert set(ls) == {"EB_0", "WB_0"}
    eb, wb = ls["EB_0"], ls["WB_0"]
    assert eb[0] == [(0.0, -width / 2), (1234.0, -width / 2)]
    assert wb[0] == [(1234.0, width / 2), (0.0, width / 2)]
    assert eb[1] == wb[1] == width and eb[2] == wb[2] == 1234.0 and eb[3] == 22.0
    # opposite-direction overtaking for SUMO's own drivers needs the neigh relation
    # (docs/cosim.md "Networks")
    assert eb[4] == "WB_0" and wb[4] == "EB_0"


def test_one_way_lanes_centred_on_the_centre_line(tmp_path):
    net = build_network(RoadGeometry("one_way", 800.0, 3.5, 25.0), tmp_path)
    ls = lanes(net)
    assert set(ls) == {"R_0", "R_1"}
    assert ls["R_0"][0] == [(0.0, -1.75), (800.0, -1.75)]
    assert ls["R_1"][0] == [(0.0, 1.75), (800.0, 1.75)]


def test_networks_are_cached_by_parameters(tmp_path):
    a = build_network(RoadGeometry("two_way", 1000.0, 3.5, 25.0), tmp_path)
    mtime = a.stat().st_mtime_ns
    assert build_network(RoadGeometry("two_way", 1000.0, 3.5, 25.0), tmp_path) == a
    assert a.stat().st_mtime_ns == mtime          # not rebuilt
    b = build_network(RoadGeometry("two_way", 1000.0, 3.25, 25.0), tmp_path)
    assert b != a and b.exists()


def test_an_unwritable_cache_falls_back_to_a_temporary_one_with_a_note(tmp_path, monkeypatch, capsys):
    import sumo_net.build as B
    blocker = tmp_path / "a file"
    blocker.write_text("not a directory")
    monkeypatch.setenv("COSIM_CACHE_DIR", str(blocker / "cache"))      # mkdir fails under a file
    monkeypatch.setattr(B, "_process_cache", [])
    a = build_network(RoadGeometry("two_way", 900.0, 3.5, 25.0))
    b = build_network(RoadGeometry("one_way", 900.0, 3.5, 25.0))
    assert a.parent == b.parent and not a.parent.is_relative_to(blocker)
    assert set(lanes(a)) == {"EB_0", "WB_0"} and set(lanes(b)) == {"R_0", "R_1"}
    assert build_network(RoadGeometry("two_way", 900.0, 3.5, 25.0)) == a         # cached there
    err = capsys.readouterr().err
    assert err.count("note: the network cache") == 1                            # said once
    assert f"{blocker / 'cache' / 'nets'} cannot be written" in err and "COSIM_CACHE_DIR" in err
    # a directory asked for explicitly does not fall back: its failure is the caller's
    with pytest.raises(OSError):
        build_network(RoadGeometry("two_way", 950.0, 3.5, 25.0), blocker / "mine")


def test_a_run_with_an_unwritable_cache_still_runs_and_leaves_nothing(tmp_path):
    import os
    import re
    import subprocess
    import sys

    from tests.conftest import ROOT
    blocker = tmp_path / "a file"
    blocker.write_text("not a directory")
    env = {**os.environ, "COSIM_CACHE_DIR": str(blocker / "cache")}
    p = subprocess.run([sys.executable, "-m", "cosim", "run", str(ROOT / "scenarios" / "seed_oncoming_car.yaml"),
                        "--out", str(tmp_path / "run")], capture_output=True, text=True, env=env, timeout=300)
    assert p.returncode == 0, p.stderr
    assert "scenario seed-oncoming-car: overtake" in p.stdout
    tmp = re.search(r"builds its networks in (\S+) \(removed at exit\)", p.stderr).group(1)
    assert not os.path.exists(tmp)                       # removed when the process ended
