"""Every kind of bad scenario file gets its own clear message: file, field, what is wrong;
exit status 2 from `cosim validate` and `cosim run`, and no traceback."""
import time
from pathlib import Path

import pytest

from cosim.cli import main
from cosim.scenario import MAX_FILE_BYTES
from tests.conftest import ROOT

BAD = sorted((ROOT / "tests" / "data" / "bad").glob("*.yaml"))
SCENARIOS = sorted((ROOT / "scenarios").glob("*.yaml"))


def expected(path: Path) -> str:
    first = path.read_bytes().split(b"\n", 1)[0].decode("ascii")
    assert first.startswith("# expect: "), path
    return first[len("# expect: "):]


def is_batch_file(path: Path) -> bool:
    return path.name.startswith("batch_")


@pytest.mark.parametrize("path", BAD, ids=[p.stem for p in BAD])
@pytest.mark.parametrize("command", ["validate", "run", "batch"])
def test_bad_file_is_rejected_with_a_message_naming_file_and_field(path, command, capsys, tmp_path):
    out = tmp_path / "out"
    argv = [command, str(path)] + (["--out", str(out)] if command != "validate" else [])
    t0 = time.monotonic()
    assert main(argv) == 2
    assert time.monotonic() - t0 < 5.0          # hostile files end fast (memory: test_hostile_input)
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert lines and all(ln.startswith(f"{path}: ") for ln in lines), err
    # the file's own kind of command reports exactly the expected problem; the other kind
    # (`cosim run` on a batch file, `cosim batch` on a scenario file) still names file and field
    own = command == "validate" or (command == "batch") == is_batch_file(path)
    if own:
        assert any(expected(path) in ln for ln in lines), err
    assert not out.exists() or not any(out.iterdir())


def test_corpus_is_large_and_each_message_distinct():
    assert len(BAD) >= 30
    assert len({expected(p) for p in BAD}) >= 28


def test_every_problem_of_a_file_is_reported(tmp_path, capsys):
    f = tmp_path / "many.yaml"
    f.write_text("name: x\nsimulation: {duration: 20}\n"
                 "ego: {x: 100, speed: -1, set_speed: -1, colour: red}\n")
    assert main(["validate", str(f)]) == 2
    err = capsys.readouterr().err
    assert f"{f}: ego.speed: must be >= 0" in err
    assert f"{f}: ego.set_speed: must be >= 0" in err
    assert f"{f}: ego.colour: unknown key" in err


def test_huge_file_is_refused_before_parsing(tmp_path, capsys):
    f = tmp_path / "huge.yaml"
    f.write_text("name: huge\ndescription: '" + "x" * (MAX_FILE_BYTES + 10) + "'\n")
    assert main(["validate", str(f)]) == 2
    assert "file too large" in capsys.readouterr().err


def test_missing_file_and_yaml_tags_do_nothing_harmful(tmp_path, capsys):
    assert main(["validate", str(tmp_path / "nope.yaml")]) == 2
    assert "file not found" in capsys.readouterr().err
    marker = tmp_path / "hacked"
    f = tmp_path / "tag.yaml"
    f.write_text(f"name: !!python/object/apply:os.system ['touch {marker}']\n")
    assert main(["validate", str(f)]) == 2
    assert not marker.exists()


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_bundled_scenarios_are_valid(path, capsys):
    assert main(["validate", str(path)]) == 0


def test_usage_errors_exit_2(capsys):
    with pytest.raises(SystemExit) as e:
        main(["run"])
    assert e.value.code == 2
    with pytest.raises(SystemExit) as e:
        main(["run", "x.yaml", "--driver", "robot"])
    assert e.value.code == 2
