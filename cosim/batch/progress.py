"""Progress of a batch when stderr is not a terminal (nohup, slurm, a CI log, a pipe): plain lines
such as ``batch-name: 120/500 runs (24 %), 2 errors, 3.1 runs/s, 2 min left``, one every
EVERY_S seconds or every EVERY_SHARE of the runs, whichever comes first, and one at the end
(docs/formats.md "The cosim command"). On a terminal the bar is tqdm's."""
from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TextIO

EVERY_S = 10.0        # s of wall time between two lines at most
EVERY_SHARE = 0.05    # or this share of the batch's runs


class LineProgress:
    """The subset of tqdm's interface that Rows uses: update, set_postfix, close."""

    def __init__(self, total: int, initial: int = 0, desc: str = "", file: TextIO | None = None,
                 clock: Callable[[], float] = time.monotonic):
        self.total, self.n, self.desc = total, initial, desc
        self.file = file if file is not None else sys.stderr
        self.clock = clock
        self.start_n, self.t0 = initial, clock()
        self.errors = 0
        self._last_t, self._last_n = self.t0, initial
        self._step = max(1, int(total * EVERY_SHARE + 0.999999))
        self._closed = False
        self._line()                    # at once: the log shows that the batch has started

    def update(self, k: int = 1) -> None:
        self.n += k
        now = self.clock()
        if now - self._last_t >= EVERY_S or self.n - self._last_n >= self._step:
            self._line()

    def set_postfix(self, errors: int | None = None, refresh: bool = False, **_: object) -> None:
        if errors is not None:
            self.errors = int(errors)

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            if self.n != self._last_n:
                self._line()

    def _line(self) -> None:
        now = self.clock()
        share = 100.0 * self.n / self.total if self.total else 100.0
        parts = [f"{self.desc}: {self.n}/{self.total} runs ({share:.0f} %)"]
        if self.errors:
            parts.append(f"{self.errors} errors")
        done, dt = self.n - self.start_n, now - self.t0
        if done > 0 and dt > 0:
            rate = done / dt
            parts.append(f"{rate:.3g} runs/s")
            if self.n < self.total:
                parts.append(f"{_duration((self.total - self.n) / rate)} left")
        print(", ".join(parts), file=self.file, flush=True)
        self._last_t, self._last_n = now, self.n


def _duration(s: float) -> str:
    if s < 90:
        return f"{s:.0f} s"
    if s < 5400:
        return f"{s / 60:.0f} min"
    return f"{s / 3600:.1f} h"
