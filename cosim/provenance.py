"""Which code made a result: the source revision of the project, recorded in batch.json and
search.json and printed by `cosim --version` (docs/formats.md "batch.json").

A result in a paper should name the code that made it. The package version says little while
the code is worked on; run from a git checkout (the usual install here, `pip install -e .`),
the commit and whether the work tree had uncommitted changes say exactly. Only the project's
own checkout is asked, the directory holding its pyproject.toml beside the `cosim` package, so
an install inside some other repository is never taken for ours.
"""
from __future__ import annotations

import functools
import subprocess
from pathlib import Path

SOURCE_ROOT = Path(__file__).resolve().parent.parent      # the checkout, in a source install


@functools.cache
def source_revision() -> dict:
    """{"git_commit": the checkout's HEAD, "git_dirty": whether tracked files differ from it};
    both None outside a git checkout of the project or without git."""
    none = {"git_commit": None, "git_dirty": None}
    if not ((SOURCE_ROOT / "pyproject.toml").is_file() and (SOURCE_ROOT / ".git").exists()):
        return none
    try:
        head = subprocess.run(["git", "-C", str(SOURCE_ROOT), "rev-parse", "--verify", "HEAD"],
                              capture_output=True, text=True, timeout=10)
        status = subprocess.run(["git", "-C", str(SOURCE_ROOT), "status", "--porcelain",
                                 "--untracked-files=no"], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):        # no git, or it hangs
        return none
    if head.returncode != 0 or status.returncode != 0:
        return none
    return {"git_commit": head.stdout.strip(), "git_dirty": bool(status.stdout.strip())}


def describe() -> str:
    """The revision for people: "git 1a2b3c4d5e6f" (", with uncommitted changes"), or ""."""
    rev = source_revision()
    if not rev["git_commit"]:
        return ""
    return f"git {rev['git_commit'][:12]}" + (", with uncommitted changes" if rev["git_dirty"] else "")
