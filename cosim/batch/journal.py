"""The journal of a batch, DIR/runs.jsonl: one JSON line per finished run, appended and flushed
to disk as each run finishes, so that nothing finished is lost to a crash or Ctrl-C, `--resume`
runs only what is missing and `cosim report` counts every finished run (docs/formats.md "Batch
results")."""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

JOURNAL = "runs.jsonl"


def read_journal(out_dir: Path, runs: int | None = None, name: str = JOURNAL) -> dict[int, dict]:
    """{run: row} of every complete line of DIR/runs.jsonl (or DIR/`name`; the last one wins
    for a run)."""
    path = Path(out_dir) / name
    rows: dict[int, dict] = {}
    if not path.is_file():
        return rows
    with open(path, encoding="utf-8") as f:
        for line in f:
            if not line.endswith("\n"):
                break                         # a line cut by a crash
            try:
                row = json.loads(line)
                i = int(row["run"])
            except (ValueError, KeyError, TypeError):
                continue
            if runs is None or 0 <= i < runs:
                rows[i] = row
    return rows


def json_default(v: Any) -> Any:
    """numpy scalars and arrays as plain values; anything else as its str."""
    if hasattr(v, "item") and callable(v.item):
        try:
            return v.item()
        except (TypeError, ValueError):
            pass
    if hasattr(v, "tolist"):
        return v.tolist()
    return str(v)


def journal_line(row: dict) -> str:
    """A row as its journal line (without the line end)."""
    return json.dumps(row, default=json_default)


def _trim(path: Path) -> None:
    """Cut a last line left unfinished by a crash, so appended rows start on a line of their own."""
    if not path.is_file():
        return
    with open(path, "rb+") as f:
        data = f.read()
        if data and not data.endswith(b"\n"):
            f.truncate(data.rfind(b"\n") + 1)


class Journal:
    """DIR/runs.jsonl (or DIR/`name`) open for appending: a fresh one, or (`resume`) the one
    already there."""

    def __init__(self, out_dir: Path, resume: bool, name: str = JOURNAL):
        path = Path(out_dir) / name
        if not resume:
            path.unlink(missing_ok=True)
        _trim(path)
        self._file = open(path, "a", encoding="utf-8")

    def append(self, line: str) -> None:
        """Write one line (`journal_line`) and flush it to disk."""
        self._file.write(line + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        try:
            self._file.close()
        except OSError:
            pass
