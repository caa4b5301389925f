"""Run files (docs/formats.md "Run files"), each written atomically: a temp file in the same
directory, then os.replace, so a crash never leaves a half-written file."""
from __future__ import annotations

import json
import os
import secrets
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any


def temp_beside(path: Path) -> Path:
    """A new empty file beside `path`, for writing it atomically. Created with mode 0666 less
    the umask, as the user's own programs create files (mkstemp would make it 0600, unreadable
    to the colleagues the umask lets in)."""
    while True:
        tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}.tmp")
        try:
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o666))
            return tmp
        except FileExistsError:
            continue


def atomic_write(path: Path, write: Callable[[Path], Any]) -> None:
    """Call write(tmp) on a temporary file beside `path`, flush it to disk, rename it to `path`."""
    path = Path(path)
    tmp = temp_beside(path)
    try:
        write(tmp)
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write(path, lambda p: p.write_text(text, encoding="utf-8"))


def copy_file(source: Path, path: Path) -> None:
    """A copy of `source` at `path`, written atomically."""
    atomic_write(path, lambda p: shutil.copyfile(source, p))


def write_json(path: Path, obj) -> None:
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=False, allow_nan=False) + "\n")


def write_figure(fig: Any, path: Path, **savefig: Any) -> None:
    """A matplotlib figure written atomically to `path`, in the format of its suffix (png, pdf,
    svg), the same bytes for the same figure: PDF and SVG without their creation date, SVG's
    element ids from a fixed salt instead of random ones."""
    import matplotlib

    fmt = Path(path).suffix[1:]
    meta = {"pdf": {"CreationDate": None}, "svg": {"Date": None}}.get(fmt, {})
    with matplotlib.rc_context({"svg.hashsalt": "overtake-cosim"}):
        atomic_write(path, lambda p: fig.savefig(p, format=fmt, metadata=meta, **savefig))
