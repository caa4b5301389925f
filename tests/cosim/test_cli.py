"""The `cosim` command end to end: run files, overwrite protection, exit statuses."""
import json
import subprocess
import sys

import pandas as pd
import yaml

from cosim.cli import main
from tests.conftest import ROOT, SCENARIOS, make_scenario

TRACE = ["t", "x", "y", "psi", "vx", "vy", "yaw_rate", "accel_cmd", "steer_cmd", "beta", "gamma",
         "gamma_ref", "y_ref", "mode"]
SUMMARY = ["scenario", "outcome", "overtakes", "collisions", "sumo_collisions", "min_gap_m",
           "min_ttc_s", "time_in_left_lane_s", "max_abs_steer_rad", "max_abs_accel_mps2",
           "max_abs_lat_accel_mps2", "rms_tracking_error_m", "plans", "plan_failures",
           "plan_ms_median", "plan_ms_max", "sim_time_s", "wall_time_s", "seed"]


def test_run_writes_the_run_files_and_plots(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", str(SCENARIOS / "seed_multiple_reoptimisation.yaml"), "--out", str(out), "--plot"]) == 0
    printed = capsys.readouterr().out
    assert "seed-multiple-reoptimisation: overtake" in printed
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary)[:len(SUMMARY)] == SUMMARY
    assert summary["seed"] == 1 and summary["sim_time_s"] == 40.0
    tr = pd.read_csv(out / "trace.csv")
    assert list(tr.columns) == TRACE and len(tr) == 801
    assert set(tr["mode"]) <= {"cruise", "follow", "overtake"}
    plans = pd.read_csv(out / "plans.csv")
    assert list(plans.columns)[:6] == ["t", "status", "accepted", "solve_ms", "iterations", "reason"]
    assert {"code", "trigger", "order", "solver_calls"} <= set(plans.columns)
    assert len(plans) == summary["plans"] == 21
    traffic = pd.read_csv(out / "traffic.csv")
    assert list(traffic.columns)[:6] == ["t", "id", "x", "y", "speed", "lane"]
    assert set(traffic.id) == {"lead"}
    for png in ("trajectory.png", "inputs.png", "speeds.png", "timeline.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_run_refuses_a_non_empty_output_directory_unless_forced(tmp_path, capsys):
    scn = tmp_path / "s.yaml"
    scn.write_text(yaml.safe_dump(make_scenario(simulation={"duration": 2, "step": 0.05, "seed": 1})))
    out = tmp_path / "out"
    out.mkdir()
    (out / "precious.txt").write_text("keep me")
    assert main(["run", str(scn), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"{out}: output directory is not empty (use --force" in err
    assert not (out / "summary.json").exists()
    assert main(["run", str(scn), "--out", str(out), "--force"]) == 0
    assert (out / "summary.json").exists() and (out / "precious.txt").read_text() == "keep me"


def test_unwritable_output_directory_is_a_clear_error(tmp_path, capsys):
    scn = tmp_path / "s.yaml"
    scn.write_text(yaml.safe_dump(make_scenario()))
    # /proc refuses new directories even to root (CI runs as root)
    assert main(["run", str(scn), "--out", "/proc/cosim-test/out"]) == 2
    assert "/proc/cosim-test/out: output directory is not writable" in capsys.readouterr().err


def test_output_path_that_is_a_file_is_refused(tmp_path, capsys):
    scn = tmp_path / "s.yaml"
    scn.write_text(yaml.safe_dump(make_scenario()))
    f = tmp_path / "file"
    f.write_text("")
    assert main(["run", str(scn), "--out", str(f)]) == 2
    assert "is not a directory" in capsys.readouterr().err


def test_a_collision_is_a_result_not_a_failure(tmp_path, capsys):
    scn = tmp_path / "crash.yaml"
    scn.write_text(yaml.safe_dump(make_scenario(
        ego={"x": 300, "speed": 15.0, "set_speed": 15.0},
        traffic=[{"id": "rammer", "lane": "ego", "x": 240, "speed": 25.0}])))
    assert main(["run", str(scn), "--out", str(tmp_path / "o")]) == 0
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["outcome"] == "collision"


def test_console_script_exit_status_and_no_traceback(tmp_path):
    cosim = ROOT / ".venv" / "bin" / "cosim"
    exe = [str(cosim)] if cosim.exists() else [sys.executable, "-m", "cosim"]
    bad = ROOT / "tests" / "data" / "bad" / "negative_speed.yaml"
    p = subprocess.run(exe + ["validate", str(bad)], capture_output=True, text=True)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert "traffic[1].speed: must be >= 0 (got -3)" in p.stderr
    p = subprocess.run(exe + ["validate", str(SCENARIOS / "free_road_cruise.yaml")], capture_output=True, text=True)
    assert p.returncode == 0 and "ok" in p.stdout
