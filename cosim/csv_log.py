"""Run files written row by row as the run goes (trace.csv, traffic.csv), so that a long run
keeps none of them in memory.

The bytes are those pandas' to_csv gives for the same rows: each float as Python's shortest
round-trip repr, NaN as an empty field, strings as they are (minimal quoting), '\n' line ends.
The rows go to a temporary file beside the target that `commit()` renames into place; a log
dropped without commit (the run failed or was interrupted) removes its temporary file, so no
partial file is ever left.
"""
from __future__ import annotations

import contextlib
import csv
import math
import os
import weakref
from collections.abc import Sequence
from pathlib import Path
from typing import IO

from .outputs import temp_beside


def plain_row_format(n: int) -> str:
    """The %-format of a row of n fields as the csv writer writes it when no field needs
    quoting (no delimiter, quote, line end or NaN to blank): each field as its str (the
    writer's own conversion, a float's shortest repr), commas, '\\n'. One `%` does what the
    writer does field by field, in about two thirds of its time (a trace row, bench_replay)."""
    return ",".join(["%s"] * n) + "\n"


def _drop(file: IO, tmp: Path) -> None:
    with contextlib.suppress(OSError):     # a full disk fails the last flush: dropped anyway
        file.close()
    tmp.unlink(missing_ok=True)


class CsvLog:
    def __init__(self, path: Path, columns: Sequence[str]):
        self.path = Path(path)
        self._tmp = temp_beside(self.path)
        self._file = open(self._tmp, "w", encoding="utf-8", newline="", buffering=1 << 20)
        self._drop = weakref.finalize(self, _drop, self._file, self._tmp)
        self._rows = csv.writer(self._file, lineterminator="\n")
        self._rows.writerow(columns)
        self.writerow = self._rows.writerow      # one row as it is (no NaN in it)
        self.writerows = self._rows.writerows    # rows as they are
        # a line formatted as the writer would (plain_row_format), '\n' included
        self.write_line = self._file.write

    def writerow_with_nan(self, row: Sequence) -> None:
        """One row whose floats may be NaN (written as an empty field, as pandas does)."""
        self._rows.writerow(["" if isinstance(v, float) and math.isnan(v) else v for v in row])

    def drop(self) -> None:
        """Close and remove the temporary file (the run's files cannot be kept)."""
        self._drop()

    def commit(self) -> None:
        """Flush to disk and rename into place (the temporary file is removed if that fails)."""
        self._file.flush()
        os.fsync(self._file.fileno())
        self._file.close()
        os.replace(self._tmp, self.path)
        self._drop.detach()
