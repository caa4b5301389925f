"""Which varied parameters the outcomes of a batch depend on: partial rank correlation
coefficients (PRCC), `cosim report DIR --sensitivity` (docs/formats.md "cosim report").

PRCC is the usual sensitivity measure of a Latin hypercube or random design with monotone
effects (Marino, Hogue, Ray and Kirschner, "A methodology for performing global uncertainty and
sensitivity analysis in systems biology", J. Theor. Biol. 254, 2008, section 3.3): rank every
varied parameter and the output, remove from the parameter's ranks and from the output's ranks
their linear fit on the other parameters' ranks, and correlate the two residuals. It lies in
[-1, 1]: the sign says which way the output moves as the parameter grows, the others held, and
its size how monotone that is. Its p-value is that of the t statistic
t = PRCC sqrt((n - 2 - k) / (1 - PRCC^2)) with n - 2 - k degrees of freedom, k the number of
other parameters (ibid., eq. 6).

Outputs: success (1 for an `overtake`, else 0), and the runs' min TTC, min gap and time in the
left lane. Only numeric varied paths with at least two values enter; runs with an `error`
outcome, or without the output (a min TTC that never arose), are left out of that output's
coefficients.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

OUTPUTS = ("success", "min_ttc_s", "min_gap_m", "time_in_left_lane_s")


def prcc(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(PRCC, p-value) of each column of the design `x` (n runs x k parameters) with the output
    `y` (n values); NaN where it is undefined (a constant column or output, too few runs)."""
    from scipy.stats import rankdata
    from scipy.stats import t as student_t

    n, k = x.shape
    coef = np.full(k, np.nan)
    p = np.full(k, np.nan)
    dof = n - 2 - (k - 1)
    if dof < 1:
        return coef, p
    rx = np.column_stack([rankdata(x[:, j]) for j in range(k)])
    ry = rankdata(y)
    for j in range(k):
        others = np.column_stack([np.ones(n), np.delete(rx, j, axis=1)])
        res_x = rx[:, j] - others @ np.linalg.lstsq(others, rx[:, j], rcond=None)[0]
        res_y = ry - others @ np.linalg.lstsq(others, ry, rcond=None)[0]
        sx, sy = np.linalg.norm(res_x), np.linalg.norm(res_y)
        if sx < 1e-9 * n or sy < 1e-9 * n:
            continue                     # the parameter, or the output, explained by the others
        r = float(np.clip(res_x @ res_y / (sx * sy), -1.0, 1.0))
        coef[j] = r
        if abs(r) < 1.0:
            tstat = r * np.sqrt(dof / (1.0 - r * r))
            p[j] = float(2.0 * student_t.sf(abs(tstat), dof))
        else:
            p[j] = 0.0
    return coef, p


def sensitivity(df: pd.DataFrame, varied: Sequence[str], split: str | None = None) -> pd.DataFrame | None:
    """One row per numeric varied path: its PRCC with each output and their p-values
    (`prcc[<output>]`, `p[<output>]`), and the runs without error they rest on (`runs`); None
    without a numeric varied path of two values or more, or with too few runs.

    `split` (ego.driver, or the paired path of a paired design): one block of rows per value of
    that column, which comes first, so that two drivers' runs are never mixed in one
    coefficient."""
    if split is not None and split in df.columns and df[split].nunique() > 1:
        blocks = []
        for value, part in df.groupby(split, sort=True):
            t = sensitivity(part, [v for v in varied if v != split])
            if t is not None:
                t.insert(0, split, value)
                blocks.append(t)
        return pd.concat(blocks, ignore_index=True) if blocks else None
    ok = df[df["outcome"].astype(str) != "error"]
    paths = [v for v in varied if v in ok.columns and pd.api.types.is_numeric_dtype(ok[v])
             and not pd.api.types.is_bool_dtype(ok[v]) and ok[v].nunique() > 1]
    if not paths or len(ok) < len(paths) + 3:
        return None
    rows = {p: {"path": p} for p in paths}
    for out in OUTPUTS:
        y = (ok["outcome"].astype(str) == "overtake").astype(float) if out == "success" else ok.get(out)
        if y is None:
            continue
        keep = y.notna() & ok[paths].notna().all(axis=1)
        coef, p = prcc(ok.loc[keep, paths].to_numpy(float), y[keep].to_numpy(float))
        for path, c, pv in zip(paths, coef, p, strict=True):
            rows[path][f"prcc[{out}]"] = c
            rows[path][f"p[{out}]"] = pv
    table = pd.DataFrame(list(rows.values()))
    table.insert(1, "runs", len(ok))
    return table
