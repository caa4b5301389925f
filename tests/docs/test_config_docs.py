"""The configuration tables of docs/ are the configuration trees, setting for setting: a setting
added, renamed or changed (default, unit, bounds, meaning) without its docs fails here.

`make config-tables` (these tests with COSIM_WRITE_DOCS=1) rewrites the tables from the dataclasses."""
from __future__ import annotations

import os

import pytest

from ego.control_config import ControlConfig
from ego.planner.config import PlannerConfig
from ego.settings import markdown_table
from tests.conftest import ROOT

DOCS = ROOT / "docs"
# (page, configuration tree): the generated table sits between these two lines
TABLES = [("planner.md", PlannerConfig), ("architecture.md", ControlConfig)]
BEGIN = "<!-- generated from {name} by `make config-tables`: edit the dataclass, not this table -->"
END = "<!-- end of the generated table -->"


def _split(text: str, tree: type) -> tuple[str, str, str]:
    begin = BEGIN.format(name=tree.__name__)
    head, sep, rest = text.partition(begin + "\n")
    table, sep2, tail = rest.partition(END)
    if not (sep and sep2):
        raise AssertionError(f"no generated {tree.__name__} table (markers {begin!r} ... {END!r})")
    return head + sep, table, sep2 + tail


@pytest.mark.parametrize("page,tree", TABLES, ids=[t.__name__ for _, t in TABLES])
def test_docs_table_is_the_configuration(page, tree):
    path = DOCS / page
    head, table, tail = _split(path.read_text(encoding="utf-8"), tree)
    if os.environ.get("COSIM_WRITE_DOCS") == "1" and table != markdown_table(tree):
        path.write_text(head + markdown_table(tree) + tail, encoding="utf-8")
        return
    assert table == markdown_table(tree), f"docs/{page} is out of date: run `make config-tables`"

