"""The CLI habits of issue 14: --version, --set overrides, a batch file given to `cosim run`,
--workers with --scheduler, `cosim schema`, and progress lines when stderr is not a terminal."""
import io
import json
import re
import subprocess
import sys

import pandas as pd
import pytest
import yaml

import tests.batch_helpers as H
from cosim.batch.progress import EVERY_S, LineProgress
from cosim.cli import main
from cosim.scenario import load_scenario
from tests.conftest import ROOT

SCENARIOS = ROOT / "scenarios"
SEED = SCENARIOS / "seed_oncoming_car.yaml"


def test_version(capsys):
    from importlib.metadata import version

    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    # the version, then the checkout's commit when run from one (tests/cosim/test_provenance.py)
    out = capsys.readouterr().out.strip()
    assert re.fullmatch(rf"cosim {re.escape(version('overtake-cosim'))}"
                        r"( \(git [0-9a-f]{12}(, with uncommitted changes)?\))?", out), out


def test_help_explains_the_positionals(capsys):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    out = capsys.readouterr().out
    assert "the scenario file" in out and "--set PATH=VALUE" in out


def test_set_overrides_the_run_and_its_scenario_copy(tmp_path, capsys):
    """A real run with overrides: the summary has the overridden seed, the run is what the
    overridden file gives (same trace as a file with the values written in), and
    DIR/scenario.yaml reproduces it."""
    out = tmp_path / "run"
    rc = main(["run", str(SEED), "--out", str(out), "--set", "simulation.seed=7",
               "--set", "simulation.duration=4", "--set", "traffic.lead.speed=14.5",
               "--set", "ego.mass=1500"])
    assert rc == 0, capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["seed"] == 7 and summary["sim_time_s"] == pytest.approx(4.0)
    copy = load_scenario(out / "scenario.yaml")
    assert copy.simulation.seed == 7 and copy.traffic[0].speed == 14.5 and copy.ego.mass == 1500
    # the same values written in a file: the same trace, byte for byte
    data = yaml.safe_load(SEED.read_text())
    data["simulation"].update(seed=7, duration=4)
    data["traffic"][0]["speed"] = 14.5
    data["ego"]["mass"] = 1500
    f = tmp_path / "written.yaml"
    f.write_text(yaml.safe_dump(data))
    assert main(["run", str(f), "--out", str(tmp_path / "written")]) == 0
    assert (tmp_path / "written" / "trace.csv").read_bytes() == (out / "trace.csv").read_bytes()


def test_set_adds_a_section_the_file_leaves_out(tmp_path, capsys):
    """--set planner.intervals=60 on a scenario without a `planner` section: the run plans on
    that grid (its plans have 61 corridor nodes) and DIR/scenario.yaml has the section."""
    base = SCENARIOS / "oncoming_stream.yaml"
    assert "planner" not in yaml.safe_load(base.read_text())
    out = tmp_path / "run"
    rc = main(["run", str(base), "--out", str(out), "--plans-detail", "--set", "planner.intervals=60",
               "--set", "simulation.duration=3", "--set", "flows.oncoming.rate=0"])
    assert rc == 0, capsys.readouterr().err
    assert load_scenario(out / "scenario.yaml").planner.intervals == 60
    detail = pd.read_parquet(out / "plans_detail.parquet")
    solved = detail[detail["status"] == "solved"]
    assert len(solved) and all(len(x) == 61 for x in solved["corridor_x"])


@pytest.mark.parametrize("sets, expected", [
    (["traffic.nope.x=3"], "--set traffic.nope.x: addresses nothing in"),
    (["ego.colour=red"], "--set ego.colour: addresses nothing in"),
    (["plannr.intervals=60"], "--set plannr.intervals: addresses nothing in"),
    (["traffic.lead.sped=3"], "such field) (did you mean 'speed'?)"),
    (["simulation.seed"], "--set simulation.seed: must be PATH=VALUE"),
    (["simulation.seed=-1"], "(with --set): simulation.seed: must be >= 0 (got -1)"),
    (["ego.driver=bogus"], "(with --set): ego.driver: must be one of"),
    (["traffic.lead.speed=[1"], "--set traffic.lead.speed=[1: VALUE is not a YAML value"),
])
def test_bad_overrides_exit_2_naming_them(tmp_path, capsys, sets, expected):
    args = ["run", str(SEED), "--out", str(tmp_path / "o")]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert expected in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()          # refused before anything is written


def test_run_on_a_batch_file_says_so(capsys):
    assert main(["run", str(SCENARIOS / "batch_compare_seed.yaml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "this is a batch file" in err[0] and "cosim batch" in err[0]


def test_workers_with_scheduler_refused(tmp_path, capsys):
    assert main(["batch", str(SCENARIOS / "batch_compare_seed.yaml"), "--out", str(tmp_path / "b"),
                 "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"]) == 2
    assert "--workers and --scheduler: choose one" in capsys.readouterr().err
    assert not (tmp_path / "b").exists()


@pytest.mark.parametrize("kind, keys", [("scenario", {"road", "simulation", "ego", "planner"}),
                                        ("batch", {"scenario", "runs", "vary", "pair_by"})])
def test_schema_is_json_schema_of_the_files(capsys, kind, keys):
    assert main(["schema", kind]) == 0
    schema = json.loads(capsys.readouterr().out)
    assert keys <= set(schema["properties"]) and schema["additionalProperties"] is False
    if kind == "scenario":       # planner.class under its YAML name, not the Python one
        planner = schema["$defs"]["Planner"]["properties"]
        assert "class" in planner and "planner_class" not in planner
        assert set(yaml.safe_load(SEED.read_text())) <= set(schema["properties"])


class FakeClock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_line_progress_every_5_percent_or_10_s():
    f, clock = io.StringIO(), FakeClock()
    p = LineProgress(200, 0, "fam", file=f, clock=clock)
    for _i in range(200):
        clock.t += 0.1          # 200 runs in 20 s: 5 % (10 runs) comes first
        p.update(1)
    p.close()
    lines = f.getvalue().splitlines()
    assert lines[0].startswith("fam: 0/200 runs (0 %)")
    assert len(lines) == 1 + 20 and lines[-1].startswith("fam: 200/200 runs (100 %)")
    f, clock = io.StringIO(), FakeClock()
    p = LineProgress(10_000, 0, "slow", file=f, clock=clock)
    for _i in range(30):
        clock.t += 2.0          # a run every 2 s: a line every 10 s (5 runs), not every 500
        p.update(1)
    p.set_postfix(errors=2)
    p.close()
    lines = f.getvalue().splitlines()
    assert len(lines) == 1 + 30 * 2.0 // EVERY_S
    assert "5/10000 runs" in lines[1] and "0.5 runs/s" in lines[1] and "left" in lines[1]


def test_batch_piped_prints_progress_lines(tmp_path):
    """`cosim batch` with stderr a pipe (nohup, slurm): progress lines, no tqdm bar."""
    H.write_base(tmp_path)
    batch = H.write_batch(tmp_path, {"scenario": "base.yaml", "runs": 3, "seed": 1,
                                     "vary": {"traffic.lead.speed": {"uniform": [12, 16]}}})
    code = ("import tests.batch_helpers as H; "
            "from cosim.batch.runner import run_batch; "
            f"run_batch({str(batch)!r}, {str(tmp_path / 'out')!r}, workers=1, run_fn=H.fake_run)")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       cwd=ROOT, timeout=300)
    assert p.returncode == 0, p.stderr
    lines = [l for l in p.stderr.splitlines() if l.startswith("batch: ")]
    assert lines[0].startswith("batch: 0/3 runs") and lines[-1].startswith("batch: 3/3 runs (100 %)")
    assert "\r" not in p.stderr          # no bar redrawn in place
