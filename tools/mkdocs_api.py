"""MkDocs hook (mkdocs.yml `hooks:`): the API reference of the site, generated at every build.

One page per public module of ego/, cosim/ and sumo_net/, found by walking the packages, so that
a module added, moved or split (a package in place of a module) is documented without editing
anything here or in mkdocs.yml. Each page holds one mkdocstrings directive (`::: module`); a
package's page holds its docstring and the list of its modules. The pages are virtual: nothing is
written into docs/. The nav entry `API reference: api/index.md` of mkdocs.yml becomes the section
of every generated page.

A module is public unless its name, or the name of a package on its path, starts with an
underscore (`__init__` aside, `__main__` excluded).
"""
from __future__ import annotations

import ast
import re
from pathlib import Path

from mkdocs.structure.files import File, Files

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("ego", "cosim", "sumo_net")
SECTION = "API reference"
INDEX = "api/index.md"

Module = tuple[str, ...]        # ("cosim", "scenario")


def modules() -> list[Module]:
    """Every public module and package, sorted (a package before its modules)."""
    found: list[Module] = []
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            elif parts[-1] == "__main__":
                continue
            if not any(p.startswith("_") for p in parts):
                found.append(parts)
    return sorted(found)


def _is_package(m: Module) -> bool:
    return ROOT.joinpath(*m).is_dir()


def page(m: Module) -> str:
    """The page of a module, relative to docs/: a package is the index page of its folder."""
    return "api/" + "/".join(m) + ("/index.md" if _is_package(m) else ".md")


def summary(m: Module) -> str:
    """The first sentence of the module's docstring ('' if it has none)."""
    path = ROOT.joinpath(*m)
    path = path / "__init__.py" if path.is_dir() else path.with_suffix(".py")
    doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
    first = " ".join(doc.strip().split("\n\n")[0].split())
    return re.split(r"(?<=\.)\s(?=[A-Z`])", first, maxsplit=1)[0]


def _children(m: Module, mods: list[Module]) -> list[Module]:
    return [c for c in mods if len(c) == len(m) + 1 and c[:len(m)] == m]


def _link(target: Module, src: Module | None) -> str:
    """A relative link from the page of `src` (None: the index page) to the page of `target`."""
    here = Path(page(src) if src is not None else INDEX).parent      # `target` lies below it
    rel = Path(page(target)).relative_to(here)
    line = summary(target)
    return f"- [`{'.'.join(target)}`]({rel.as_posix()})" + (f": {line}" if line else "")


def markdown(m: Module, mods: list[Module]) -> str:
    name = ".".join(m)
    if not _is_package(m):
        # the page's title names the module: no second heading for it
        return f"# `{name}`\n\n::: {name}\n    options:\n      show_root_heading: false\n"
    # a package: its docstring, then its modules (what it re-exports is documented where it is
    # defined, not twice)
    text = (f"# `{name}`\n\n::: {name}\n    options:\n      members: false\n"
            f"      show_root_heading: false\n      show_source: false\n\n")
    kids = _children(m, mods)
    if kids:
        text += "Modules:\n\n" + "\n".join(_link(c, m) for c in kids) + "\n"
    return text


def index(mods: list[Module]) -> str:
    text = ("# API reference\n\n"
            "Generated from the docstrings of the public modules of `ego/`, `cosim/` and "
            "`sumo_net/` at every build of this site, so it matches the code it was built from. "
            "The prose pages say why the code is as it is ([architecture](../architecture.md), "
            "[planner](../planner.md), [co-simulation](../cosim.md), "
            "[file formats](../formats.md), [extending the tool](../extending.md)); these pages "
            "say what each module holds.\n")
    for pkg in PACKAGES:
        text += f"\n## `{pkg}`\n\n"
        for m in mods:
            if m[0] == pkg:
                text += "    " * (len(m) - 1) + _link(m, None) + "\n"
    return text


def _nav(m: Module, mods: list[Module]) -> dict:
    """The nav section of package `m`: its page first (a section index), then its modules."""
    items: list = [page(m)]
    for c in _children(m, mods):
        items.append(_nav(c, mods) if _is_package(c) else {c[-1]: page(c)})
    return {m[-1]: items}


def on_config(config, **kwargs):
    """Replace the nav entry `API reference: api/index.md` by the generated section."""
    mods = modules()
    section = [INDEX] + [_nav((pkg,), mods) for pkg in PACKAGES]
    for i, item in enumerate(config.nav or []):
        if isinstance(item, dict) and item.get(SECTION) == INDEX:
            config.nav[i] = {SECTION: section}
            break
    else:
        raise ValueError(f"mkdocs.yml: nav has no entry `{SECTION}: {INDEX}` for the API reference")
    return config


def on_files(files: Files, config, **kwargs) -> Files:
    mods = modules()
    files.append(File.generated(config, INDEX, content=index(mods)))
    for m in mods:
        files.append(File.generated(config, page(m), content=markdown(m, mods)))
    return files
