"""sumo.log of a run directory (docs/formats.md "sumo.log", docs/cosim.md "SUMO's messages").

SUMO writes its warnings and errors to a temporary file beside sumo.log (`--error-log`; with
`--no-warnings` nothing goes to the console); the run adds lines of its own, each starting with
"cosim: " (why SUMO did not insert a vehicle of t = 0, which SUMO does not say), and `commit()`
appends them and renames the file into place when SUMO has closed. A log dropped without commit
removes its temporary file.
"""
from __future__ import annotations

import os
import weakref
from pathlib import Path

from .outputs import temp_beside


class SumoLog:
    def __init__(self, path: Path):
        self.path = Path(path)
        self.tmp = temp_beside(self.path)          # what SUMO writes to (--error-log)
        self.notes: list[str] = []
        self._drop = weakref.finalize(self, self.tmp.unlink, missing_ok=True)

    def note(self, line: str) -> None:
        """A line of the run's own, written after SUMO's."""
        self.notes.append(f"cosim: {line}")

    def drop(self) -> None:
        """Remove the temporary file (the run's files cannot be kept)."""
        self._drop()

    def commit(self) -> None:
        """Append the run's lines, flush to disk, rename into place (after SUMO has closed)."""
        with open(self.tmp, "a", encoding="utf-8") as f:
            for line in self.notes:
                f.write(line + "\n")
            f.flush()
            os.fsync(f.fileno())
        os.replace(self.tmp, self.path)
        self._drop.detach()
