"""libsumo runs one simulation per process: a second libsumo.start silently replaces the first
(docs/cosim.md "Determinism"). This is the one lock of that rule, for the whole process.

- ``SumoSim.start`` takes it without waiting (``take``) and refuses a second simulation while one
  runs, in this thread or another;
- a batch task holds it for a whole run (``with SIMULATION_SLOT:``, waiting its turn), so that
  threads of one process (a Dask worker with several threads) run their scenarios one after the
  other; the simulation that run starts takes it again in the same thread.
"""
from __future__ import annotations

import threading

__all__ = ["SIMULATION_SLOT"]


class SimulationSlot:
    def __init__(self) -> None:
        self._lock = threading.RLock()
        self._running = False       # a simulation is started (at most one per process)

    def __enter__(self) -> SimulationSlot:
        self._lock.acquire()
        return self

    def __exit__(self, *exc: object) -> None:
        self._lock.release()

    def take(self) -> bool:
        """For a simulation about to start: False if another thread holds the slot or a
        simulation runs already; True (and the slot held) otherwise."""
        if not self._lock.acquire(blocking=False):
            return False
        if self._running:
            self._lock.release()
            return False
        self._running = True
        return True

    def give_back(self) -> None:
        """The simulation that ``take`` let start has ended."""
        self._running = False
        self._lock.release()


SIMULATION_SLOT = SimulationSlot()
