"""`cosim run --sumo-outputs` and `--sumo-arg`: SUMO's own FCD of the run, the files that let SUMO
replay it (run for real with the eclipse-sumo binary), the ego's FCD positions against
trace.csv, the pass-through options with their refusals, and the same bytes from the same run."""
import json
import os
import re
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import sumo
import yaml

from cosim import loop as loop_mod
from cosim.cli import main
from cosim.run_options import RunOptions
from cosim.runner import run_scenario
from cosim.scenario import parse_scenario
from cosim.sumo_outputs import copy_without_provenance
from ego.vehicle import vehicle_params
from tests.conftest import SCENARIOS, make_scenario

SUMO_BIN = str(Path(sumo.SUMO_HOME) / "bin" / "sumo")


def fcd_rows(path: Path) -> pd.DataFrame:
    rows = [(float(ts.get("time")), v.get("id"), float(v.get("x")), float(v.get("y")),
             float(v.get("angle")), float(v.get("speed")), v.get("type"))
            for ts in ET.parse(path).getroot() for v in ts]
    return pd.DataFrame(rows, columns=["t", "id", "x", "y", "angle", "speed", "type"])


@pytest.fixture(scope="module")
def seed_run(tmp_path_factory):
    """The seed case with an oncoming stream: an overtake through the oncoming lane."""
    d = tmp_path_factory.mktemp("sumo_outputs")
    data = yaml.safe_load((SCENARIOS / "seed_oncoming_car.yaml").read_text())
    data["flows"] = [{"id": "onc", "lane": "left", "rate": 200, "speed": 21.0, "begin": 20}]
    scn = d / "s.yaml"
    scn.write_text(yaml.safe_dump(data))
    out = d / "run"
    assert main(["run", str(scn), "--out", str(out), "--sumo-outputs",
                 "--sumo-arg", "tripinfo-output=tripinfo.xml"]) == 0
    return out


def test_the_run_directory_holds_what_sumo_needs_and_the_manifest_lists_it(seed_run):
    names = ["net.net.xml", "routes.rou.xml", "fcd.xml", "run.sumocfg", "tripinfo.xml",
             "scenario.yaml"]
    manifest = (seed_run / ".cosim-files").read_text().splitlines()
    for n in names:
        assert (seed_run / n).is_file() and n in manifest, n
    assert not [f for f in os.listdir(seed_run) if f.endswith(".tmp")]
    types = {t.get("id"): t for t in ET.parse(seed_run / "routes.rou.xml").getroot().iter("vType")}
    p = vehicle_params("volvo_s60")
    assert float(types["ego_type"].get("length")) == pytest.approx(p.length)
    assert float(types["passenger0"].get("sigma")) == 0.0 and types["ego_type"].get("color") == "red"
    fcd = fcd_rows(seed_run / "fcd.xml")
    assert {"ego", "lead", "oncoming_car"} <= set(fcd.id) and fcd.id.str.startswith("onc.").any()
    trips = ET.parse(seed_run / "tripinfo.xml").getroot()
    assert trips.tag == "tripinfos"


def test_the_ego_in_fcd_is_the_trace_at_its_front_bumper_within_5_cm(seed_run):
    """SUMO's FCD gives the front bumper; trace.csv the CoG, the footprint's centre. SUMO labels
    each FCD step with the time it began, which is the run's t."""
    trace = pd.read_csv(seed_run / "trace.csv")
    ego = fcd_rows(seed_run / "fcd.xml").query("id == 'ego'").set_index("t")
    assert trace.y.max() > 0.5                     # the pass: lateral positions are tested too
    half = 0.5 * vehicle_params("volvo_s60").length
    front_x = trace.x + half * np.cos(trace.psi)
    front_y = trace.y + half * np.sin(trace.psi)
    got = ego.reindex(trace.t.round(6))
    assert len(ego) == len(trace) and not got.x.isna().any()
    err = np.hypot(got.x.to_numpy() - front_x.to_numpy(), got.y.to_numpy() - front_y.to_numpy())
    assert err.max() < 0.05, err.max()
    assert err.max() < 0.01                       # FCD's 2 decimals, in fact
    heading = np.degrees(trace.psi.to_numpy())
    assert np.abs((90.0 - heading) - got.angle.to_numpy()).max() < 0.01


def test_sumo_replays_the_run_from_its_sumocfg(seed_run, tmp_path):
    """`sumo -c DIR/run.sumocfg`, from another working directory, runs without error and puts
    every vehicle, the ego straddling the lane line included, where the run had it."""
    replay = tmp_path / "replay.xml"
    done = subprocess.run([SUMO_BIN, "-c", str(seed_run / "run.sumocfg"), "--fcd-output",
                           str(replay)], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "Error" not in done.stderr
    a = fcd_rows(seed_run / "fcd.xml").set_index(["t", "id"])
    b = fcd_rows(replay).set_index(["t", "id"]).reindex(a.index)
    assert not b.x.isna().any()
    assert np.hypot(a.x - b.x, a.y - b.y).max() < 0.011
    # a vehicle's first step in the replay has SUMO's departure speed, then the recorded one
    t, ids = a.index.get_level_values("t"), a.index.get_level_values("id")
    later = t > pd.Series(t, index=ids).groupby(level=0).transform("min").to_numpy()
    assert (a.speed - b.speed)[later].abs().max() < 0.011
    assert (b.type[a.index.get_level_values("id") == "ego"] == "ego_type").all()


def test_a_failed_run_leaves_no_sumo_file(monkeypatch, tmp_path):
    def boom(*a, **k):
        raise RuntimeError("SUMO went away")

    monkeypatch.setattr(loop_mod.ClosedLoop, "run", boom)
    from cosim.sumo_args import parse_sumo_args
    opts = RunOptions(sumo_outputs=True, sumo_args=parse_sumo_args(["summary-output=s.xml"]))
    s = run_scenario(parse_scenario(make_scenario(), "test.yaml"), tmp_path, options=opts)
    assert s["outcome"] == "error"
    # none of the replay or pass-through files; sumo.log (SUMO's messages) stays, as for every
    # failed run (docs/formats.md "sumo.log")
    assert sorted(os.listdir(tmp_path)) == ["summary.json", "sumo.log"]


@pytest.mark.parametrize("arg, says", [
    ("step-length=0.1", "'step-length' is not an option cosim passes to SUMO"),
    ("collision.action=teleport", "'collision.action' is not an option"),
    ("tripinfo-output=../out.xml", "must be a plain file name"),
    ("tripinfo-output=.hidden.xml", "must be a plain file name"),
    ("tripinfo-output=trace.csv", "'trace.csv' is a file cosim writes itself"),
    ("device.ssm.range=-3", "must be a finite number >= 0"),
    ("tripinfo-output.write-unfinished=yes", "must be true or false"),
    ("tripinfo-output", "must be NAME=VALUE"),
])
def test_a_sumo_arg_off_the_list_is_one_line_and_exit_2(tmp_path, capsys, arg, says):
    scn = tmp_path / "s.yaml"
    scn.write_text(yaml.safe_dump(make_scenario(simulation={"duration": 2, "step": 0.05, "seed": 1})))
    out = tmp_path / "out"
    assert main(["run", str(scn), "--out", str(out), "--sumo-arg", arg]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"--sumo-arg {arg}") and says in err[0], err
    assert "Traceback" not in err[0] and not (out / "summary.json").exists()


def test_sumo_args_reach_sumo_ssm_device_and_its_file(tmp_path):
    scn = tmp_path / "s.yaml"
    scn.write_text(yaml.safe_dump(make_scenario(
        simulation={"duration": 10, "step": 0.05, "seed": 1},
        traffic=[{"id": "lead", "lane": "ego", "x": 140, "speed": 15.0}])))
    out = tmp_path / "out"
    assert main(["run", str(scn), "--out", str(out), "--sumo-arg", "device.ssm.probability=1",
                 "--sumo-arg", "device.ssm.measures=TTC DRAC",
                 "--sumo-arg", "statistic-output=stats.xml"]) == 0
    ssm = ET.parse(out / "ssm.xml").getroot()        # device.ssm.file defaults to ssm.xml in DIR
    assert ssm.tag == "SSMLog"
    assert ET.parse(out / "stats.xml").getroot().find("vehicles") is not None
    listed = (out / ".cosim-files").read_text().splitlines()
    assert "ssm.xml" in listed and "stats.xml" in listed
    assert json.loads((out / "summary.json").read_text())["outcome"] != "error"


def test_the_same_run_writes_the_same_sumo_files_into_any_directory(seed_run, tmp_path):
    """SUMO heads its files with the date and the run's options (temporary file names among
    them); the run replaces that comment by SUMO's version, so a second run of the same
    scenario into a directory of another name writes every SUMO file byte for byte again."""
    scn = seed_run.parent / "s.yaml"
    again = tmp_path / "a_directory_with_a_longer_name"
    assert main(["run", str(scn), "--out", str(again), "--sumo-outputs",
                 "--sumo-arg", "tripinfo-output=tripinfo.xml"]) == 0
    for name in ("fcd.xml", "tripinfo.xml", "net.net.xml", "routes.rou.xml", "run.sumocfg"):
        first = (seed_run / name).read_bytes()
        assert first == (again / name).read_bytes(), name
        assert b"generated on" not in first[:4096] and b".tmp" not in first[:4096], name
    head = (seed_run / "fcd.xml").read_bytes()[:200].decode()
    assert re.search(r"<!-- generated by Eclipse SUMO libsumo [0-9.]+ \(its date and options "
                     r"removed by cosim run\) -->", head), head
    assert ET.parse(seed_run / "fcd.xml").getroot().tag == "fcd-export"      # still XML


def test_a_file_without_sumo_header_is_copied_as_it_is(tmp_path):
    src, dst = tmp_path / "a.xml", tmp_path / "b.xml"
    body = b'<?xml version="1.0"?>\n<!-- a comment of its own -->\n<r>' + b"x" * 200_000 + b"</r>\n"
    src.write_bytes(body)
    copy_without_provenance(src, dst)
    assert dst.read_bytes() == body
