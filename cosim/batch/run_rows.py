"""The row of one run in the runs table, as a plain dict (no pandas: a batch builds one per
finished run while its table modules are still being imported, docs/cosim.md "Batch engine and
start-up"); cosim/batch/tables.py makes the table of them."""
from __future__ import annotations

from ..keys import SUMMARY_KEYS


def error_row(run: int, seed: int, values: dict, message: str, scenario: str = "") -> dict:
    """The row of a run that failed: outcome `error`, the message in `error`."""
    row = {"run": run, "seed": seed, **values}
    row.update({k: None for k in SUMMARY_KEYS})
    row.update({"scenario": scenario, "outcome": "error", "seed": seed, "error": message})
    return row


def result_row(run: int, seed: int, values: dict, summary: dict) -> dict:
    row = {"run": run, "seed": seed, **values}
    row.update({k: summary.get(k) for k in SUMMARY_KEYS})
    for k, v in summary.items():          # extra keys a newer runner adds
        if k not in row and k != "error":
            row[k] = v
    row["seed"] = seed
    err = summary.get("error")
    row["error"] = "" if err in (None, "") else str(err)
    return row
