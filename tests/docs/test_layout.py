"""The tests mirror the packages: a test file sits in the folder of the package it tests
(tests/ego/, tests/cosim/, tests/sumo_net/; tests/docs/ for the documentation), so a change to
a module finds its tests where the module is (README.md "Layout")."""
from tests.conftest import ROOT

TESTS = ROOT / "tests"
FOLDERS = {"ego", "cosim", "sumo_net", "docs"}


def test_every_test_file_is_in_a_package_folder():
    misplaced = [p.relative_to(ROOT).as_posix() for p in TESTS.rglob("test_*.py")
                 if p.relative_to(TESTS).parts[0] not in FOLDERS]
    assert not misplaced, f"test files outside tests/{{{','.join(sorted(FOLDERS))}}}/: {misplaced}"


def test_every_test_folder_is_a_package_or_the_docs():
    for folder in FOLDERS - {"docs"}:
        assert (ROOT / folder / "__init__.py").is_file(), folder
    for sub in (TESTS / "ego").rglob("*"):
        if sub.is_dir() and sub.name != "__pycache__" and any(sub.glob("test_*.py")):
            # tests/ego/planner/ tests ego/planner/, and so on
            assert (ROOT / sub.relative_to(TESTS) / "__init__.py").is_file(), sub
