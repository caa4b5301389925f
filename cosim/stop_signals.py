"""SIGTERM stops a command as Ctrl-C does (docs/formats.md "The cosim command").

A cluster's scheduler (SLURM's `scancel` or time limit), `timeout`, systemd and container
runtimes stop a job with SIGTERM, not Ctrl-C. Python's default for SIGTERM is to die on the
spot: a batch would leave its tables unwritten and its workers' tracebacks on stderr. With
`install()` the `cosim` process turns SIGTERM into the KeyboardInterrupt that Ctrl-C raises, so
a batch, a search or an estimate keeps every finished run, writes its tables and prints the
command that resumes it; the exit status is then 128 + the signal's number (130 for Ctrl-C, 143
for SIGTERM), as a shell reports a process killed by it.
"""
from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)

_received: list[int] = []          # the signals that stopped this process, in order


def _stop(signum: int, frame: object) -> None:
    _received.append(signum)
    raise KeyboardInterrupt


def install() -> None:
    """SIGTERM (and SIGINT, as Python's default already does) raises KeyboardInterrupt in the
    main thread. Only from the main thread, where signals are handled, and only where the
    process has its default handler: a signal its parent made it ignore (a job started with `&`
    from a script ignores SIGINT) stays ignored."""
    if threading.current_thread() is not threading.main_thread():
        return
    for sig, default in ((signal.SIGINT, signal.default_int_handler), (signal.SIGTERM, signal.SIG_DFL)):
        if signal.getsignal(sig) is default:
            signal.signal(sig, _stop)


def ignore_in_worker() -> None:
    """A worker process leaves both signals to the process that runs the batch: sent to the
    whole process group (Ctrl-C in a terminal, a scheduler stopping the job), they would
    otherwise kill the workers first and turn their unfinished runs into error rows, which a
    resume does not run again."""
    for sig in STOP_SIGNALS:
        signal.signal(sig, signal.SIG_IGN)


def exit_status() -> int:
    """128 + the number of the signal that stopped the command (130 if none was recorded: a
    KeyboardInterrupt raised by Python's own SIGINT handler)."""
    return 128 + (_received[-1] if _received else signal.SIGINT)


def reason() -> str:
    """How the command was stopped, for its last message: 'interrupted' (Ctrl-C) or
    'terminated (SIGTERM)'."""
    if _received and _received[-1] != signal.SIGINT:
        return f"terminated ({signal.Signals(_received[-1]).name})"
    return "interrupted"


@contextlib.contextmanager
def held() -> Iterator[None]:
    """Both signals held back until the block ends, then raised as KeyboardInterrupt (a search's
    trial half asked or half told could not be resumed); only in the main thread."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    old = {sig: signal.signal(sig, lambda signum, frame: caught.append(signum)) for sig in STOP_SIGNALS}
    try:
        yield
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)
    if caught:
        _received.append(caught[-1])
        raise KeyboardInterrupt
