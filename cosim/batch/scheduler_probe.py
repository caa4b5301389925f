"""Is there a Dask scheduler at an address? Asked before the address is handed to dask's Client.

Client(address, timeout=...) waits without end on a server that accepts the connection but never
answers (any TCP service that is not Dask), and on one that answers something else it fails
only while decoding it (as a MemoryError for a 3 EiB frame). One `identity` request under a hard
time limit tells a scheduler from anything else, and gives every case a clear InputError.
"""
from __future__ import annotations

import asyncio
import reprlib

from ..errors import InputError

TIMEOUT_S = 10.0


async def _identity(address: str, timeout: float):
    from distributed.comm import connect

    comm = await connect(address, timeout=timeout)
    try:
        await comm.write({"op": "identity", "reply": True})
        return await comm.read()
    finally:
        comm.abort()


def check_scheduler(address: str, timeout: float = TIMEOUT_S) -> None:
    """InputError unless a Dask scheduler answers at `address` within `timeout` s."""
    where = f"--scheduler {address}"
    try:
        reply = asyncio.run(asyncio.wait_for(_identity(address, timeout), timeout))
    except TimeoutError:
        raise InputError(f"{where}: no Dask scheduler answered within {timeout:g} s (nothing "
                         f"listens there, or the server is not a Dask scheduler)") from None
    except OSError as e:
        raise InputError(f"{where}: cannot connect to the Dask scheduler: {e}") from None
    except Exception as e:   # noqa: BLE001 - e.g. a MemoryError decoding a garbage frame length
        raise InputError(f"{where}: not a Dask scheduler (its answer cannot be read: "
                         f"{type(e).__name__})") from None
    if not (isinstance(reply, dict) and reply.get("type") == "Scheduler"):
        raise InputError(f"{where}: not a Dask scheduler (it answered {reprlib.repr(reply)})")
