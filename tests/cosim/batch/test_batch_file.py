"""Batch-file validation: every bad batch file gives its own clear InputError."""
import pytest

from cosim.batch.batch_file import load_batch, looks_like_batch, set_path, with_values
from cosim.errors import InputError
from cosim.scenario import parse_scenario
from tests.batch_helpers import BASE, write_base, write_batch
from tests.conftest import ROOT

GOOD = {
    "scenario": "base.yaml",
    "runs": 8,
    "seed": 42,
    "sampling": "random",
    "vary": {
        "traffic.lead.speed": {"uniform": [12, 18]},
        "traffic.oncoming_car.x": {"uniform": [800, 2500]},
        "ego.set_speed": {"choice": [20, 22, 25]},
        "flows.oncoming.rate": {"range": [0, 600, 100]},
    },
    "group_by": ["ego.set_speed"],
}


@pytest.fixture
def base_dir(tmp_path):
    write_base(tmp_path)
    return tmp_path


def problems_of(tmp_path, batch, name="batch.yaml"):
    p = write_batch(tmp_path, batch, name) if isinstance(batch, dict) else None
    if p is None:
        p = tmp_path / name
        p.write_text(batch, encoding="utf-8")
    with pytest.raises(InputError) as e:
        load_batch(p)
    return e.value.problems


def test_good_batch(base_dir):
    b = load_batch(write_batch(base_dir, GOOD))
    assert b.runs == 8 and b.seed == 42 and list(b.vary) == list(GOOD["vary"])
    assert b.scenario_path == base_dir / "base.yaml"
    assert b.group_by == ["ego.set_speed"]
    assert looks_like_batch(b.raw) and not looks_like_batch(BASE)


def test_paths():
    d = with_values(BASE, {"traffic.lead.speed": 12.5, "flows.oncoming.speed.mean": 18,
                           "ego.mass": 1500, "traffic.1.x": 900})
    assert next(v for v in d["traffic"] if v["id"] == "lead")["speed"] == 12.5
    assert d["flows"][0]["speed"]["mean"] == 18 and d["ego"]["mass"] == 1500
    assert d["traffic"][1]["x"] == 900
    assert BASE["traffic"][0]["speed"] == 15.0          # the base is not touched
    with pytest.raises(KeyError):
        set_path(d, "traffic.nobody.speed", 1)


@pytest.mark.parametrize("change,expected", [
    ({"vary": {"traffic.truck.speed": {"uniform": [1, 2]}}},
     "vary[traffic.truck.speed]: addresses nothing in the base scenario"),
    ({"vary": {"road.lane_widht": {"uniform": [3, 4]}}},
     "vary[road.lane_widht]: addresses nothing in the base scenario"),
    ({"vary": {"ego.set_speed.x": {"uniform": [3, 4]}}},
     "vary[ego.set_speed.x]: addresses nothing"),
    ({"vary": {"traffic.lead.speed": {"uniform": [18, 12]}}},
     "vary[traffic.lead.speed].uniform: lo > hi (18 > 12)"),
    ({"vary": {"flows.oncoming.rate": {"range": [600, 0, 100]}}},
     "vary[flows.oncoming.rate].range: lo > hi (600 > 0)"),
    ({"vary": {"flows.oncoming.rate": {"range": [0, 600, 0]}}},
     "vary[flows.oncoming.rate].range: step must be > 0"),
    ({"vary": {"ego.set_speed": {"choice": []}}}, "vary[ego.set_speed].choice: must be a non-empty list"),
    ({"vary": {"ego.set_speed": {"gauss": [1, 2]}}}, "vary[ego.set_speed]: unknown distribution 'gauss'"),
    ({"vary": {"ego.set_speed": [20, 22]}}, "vary[ego.set_speed]: must be a mapping with exactly one of"),
    ({"vary": {"ego.set_speed": {"normal": {"mean": 20, "std": -1}}}}, "vary[ego.set_speed].normal.std: must be >= 0"),
    ({"vary": {"ego.set_speed": {"uniform": [1, "x"]}}}, "vary[ego.set_speed].uniform: must be [lo, hi], two numbers"),
    ({"vary": {"simulation.seed": {"int_uniform": [1, 9]}}}, "vary[simulation.seed]: cannot be varied"),
    ({"runs": 0}, "runs: must be >= 1 (got 0)"),
    ({"runs": "many"}, "runs: must be an integer (got 'many')"),
    ({"seed": -1}, "seed: must be >= 0 (got -1)"),
    ({"sampling": "sobol"}, "sampling: must be one of 'random', 'lhs' or 'grid' (got 'sobol')"),
    ({"extra_key": 1}, "extra_key: unknown key"),
    ({"group_bi": []}, "group_bi: unknown key (did you mean 'group_by'?)"),
    ({"group_by": ["road.length"]}, "group_by[0]: 'road.length' is not a varied path"),
    ({"scenario": "missing.yaml"}, "scenario: file not found"),
    ({"scenario": "."}, "is a directory, not a file"),
    ({"sampling": "grid"}, "vary[traffic.lead.speed]: uniform [12.0, 18.0] has no grid values"),
])
def test_bad_batch_files(base_dir, change, expected):
    batch = {**GOOD, **change}
    problems = problems_of(base_dir, batch)
    assert any(p.startswith(f"{base_dir / 'batch.yaml'}: ") for p in problems), problems
    assert any(expected in p for p in problems), problems


def test_missing_keys_and_runs(base_dir):
    problems = problems_of(base_dir, {"runs": 3})
    assert any("scenario: required" in p for p in problems)
    problems = problems_of(base_dir, {k: v for k, v in GOOD.items() if k != "runs"})
    assert any("runs: required (with sampling: random)" in p for p in problems)


def test_every_problem_is_listed(base_dir):
    batch = {**GOOD, "vary": {"traffic.truck.speed": {"uniform": [1, 2]},
                              "traffic.lead.speed": {"uniform": [18, 12]}}, "group_by": ["x"]}
    problems = problems_of(base_dir, batch)
    assert len(problems) == 3


def test_not_yaml_and_not_mapping(base_dir):
    assert "invalid YAML: line 2" in problems_of(base_dir, "runs: [1, 2\n", "b1.yaml")[0]
    assert "must be a mapping" in problems_of(base_dir, "- 1\n- 2\n", "b2.yaml")[0]
    with pytest.raises(InputError, match="nope.yaml: file not found"):
        load_batch(base_dir / "nope.yaml")


def test_invalid_base_scenario(base_dir):
    write_base(base_dir, {**BASE, "simulation": {"duration": -1}}, "bad.yaml")
    problems = problems_of(base_dir, {**GOOD, "scenario": "bad.yaml"})
    assert "the base scenario" in problems[0] and any("simulation.duration" in p for p in problems[1:])


def test_optional_field_missing_from_base_is_accepted(base_dir):
    b = load_batch(write_batch(base_dir, {**GOOD, "vary": {"ego.mass": {"uniform": [1400, 1900]}},
                                          "group_by": []}))
    assert list(b.vary) == ["ego.mass"]


def test_optional_section_missing_from_base_is_accepted(base_dir):
    """planner.intervals on a base scenario without a `planner` section: the batch accepts it
    and each run's scenario gets the section with the value; the base is not touched."""
    base = {k: v for k, v in BASE.items() if k != "planner"}
    write_base(base_dir, base, "noplanner.yaml")
    b = load_batch(write_batch(base_dir, {"scenario": "noplanner.yaml", "runs": 2,
                                          "vary": {"planner.intervals": {"choice": [100, 60]}},
                                          "pair_by": ["planner.intervals"]}))
    assert list(b.vary) == ["planner.intervals"]
    d = with_values(base, {"planner.intervals": 60})
    assert d["planner"] == {"intervals": 60} and "planner" not in base
    assert parse_scenario(d, "x").planner.intervals == 60


@pytest.mark.parametrize("path, expected", [
    ("plannr.intervals", "vary[plannr.intervals]: addresses nothing in the base scenario"),
    ("planner.intervalz", "planner.intervalz: unknown key"),
    ("planner.grid.intervals", "planner.grid: unknown key"),
    ("traffic.truck.speed", "at traffic: no id 'truck'"),     # vehicles are never created
])
def test_missing_section_with_a_bad_key_is_refused(base_dir, path, expected):
    write_base(base_dir, {k: v for k, v in BASE.items() if k != "planner"}, "noplanner.yaml")
    problems = problems_of(base_dir, {"scenario": "noplanner.yaml", "runs": 2,
                                      "vary": {path: {"choice": [1, 2]}}})
    assert len(problems) == 1 and expected in problems[0], problems


def test_grid_runs_default_to_cells(base_dir):
    b = load_batch(write_batch(base_dir, {"scenario": "base.yaml", "sampling": "grid", "vary": {
        "flows.oncoming.rate": {"range": [0, 600, 100]}, "ego.set_speed": {"choice": [20, 22]}}}))
    assert b.runs == 14


def test_bundled_batch_files_are_valid():
    root = ROOT / "scenarios"
    files = sorted(root.glob("batch_*.yaml"))
    assert len(files) >= 3
    for f in files:
        b = load_batch(f)
        assert b.runs > 0 and b.vary


PAIRED = {"scenario": "base.yaml", "runs": 12, "seed": 5, "sampling": "grid",
          "vary": {"ego.driver": {"choice": ["planner", "sumo"]},
                   "flows.oncoming.rate": {"choice": [100, 300, 500]}},
          "paired": ["ego.driver"]}


def test_paired_runs_share_their_seed_and_nothing_else_does(base_dir):
    from cosim.batch.plan import plan_runs
    plans = plan_runs(load_batch(write_batch(base_dir, PAIRED)), write=False)
    by = {}
    for p in plans:
        # (repetition, rate) -> {driver: seed}
        key = (p.run // 6, p.values["flows.oncoming.rate"])
        by.setdefault(key, {})[p.values["ego.driver"]] = p.seed
        assert p.data["simulation"]["seed"] == p.seed
    assert len(by) == 6 and all(len(d) == 2 for d in by.values())
    assert all(d["planner"] == d["sumo"] for d in by.values())      # the drivers are paired
    assert len({d["planner"] for d in by.values()}) == 6            # the cells are not
    unpaired = plan_runs(load_batch(write_batch(base_dir, {**PAIRED, "paired": []})), write=False)
    assert len({p.seed for p in unpaired}) == 12


@pytest.mark.parametrize("change, problem", [
    ({"paired": ["ego.x"]}, "paired[0]: 'ego.x' is not a varied path"),
    ({"sampling": "random", "paired": ["ego.driver"]}, "paired: needs sampling: grid"),
])
def test_bad_paired(base_dir, change, problem):
    assert any(problem in p for p in problems_of(base_dir, {**PAIRED, **change}))
