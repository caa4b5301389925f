"""The paired comparison of a paired design (`pair_by`, docs/formats.md "Paired designs"): the
runs of one sampled point share its draws and its seed and differ only in the paired values, so
each value is compared with the first one point by point (DIR/paired.csv, DIR/paired.md).

For each other value B against the reference A (the first value listed): the points where both
runs finished (`pairs`), the success rates, the discordant pairs (`only_A`: A overtook and B did
not, `only_B`: the reverse) with the exact McNemar test's two-sided p-value (a binomial test of
only_A against only_A + only_B at 1/2), and the mean paired difference B - A of the main
metrics over the points where both have a value.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import pandas as pd

from .sampling import pair_values

DIFF_METRICS = ("time_in_left_lane_s", "min_ttc_s", "min_gap_m", "max_abs_accel_mps2",
                "max_abs_lat_accel_mps2", "min_return_margin_s")


def combo_label(combo: dict) -> str:
    """`planner` for one paired path, `planner, 22` for several (in pair_by order)."""
    return ", ".join(str(v) for v in combo.values())


def mcnemar_p(only_a: int, only_b: int) -> float:
    """Exact two-sided McNemar p-value (binomial test of the discordant pairs at 1/2)."""
    n = only_a + only_b
    if n == 0:
        return 1.0
    from scipy.stats import binomtest

    return float(binomtest(only_a, n, 0.5).pvalue)


def paired_table(df: pd.DataFrame, labels: Sequence[str], pair_size: int) -> pd.DataFrame | None:
    """One row per non-reference value: `labels[k]` names the k-th combination of paired values
    (run = point * pair_size + k). None with fewer than two combinations."""
    if pair_size < 2 or len(labels) != pair_size or not len(df):
        return None
    ok = df[df["outcome"].astype(str) != "error"]
    point = ok["run"] // pair_size
    k = ok["run"] % pair_size
    by_k = {j: ok[k == j].set_index(point[k == j]) for j in range(pair_size)}
    ref = by_k[0]
    rows = []
    for j in range(1, pair_size):
        other = by_k[j]
        both = ref.index.intersection(other.index)
        a, b = ref.loc[both], other.loc[both]
        sa, sb = a["outcome"].astype(str) == "overtake", b["outcome"].astype(str) == "overtake"
        only_a, only_b = int((sa & ~sb).sum()), int((sb & ~sa).sum())
        n = len(both)
        row = {"reference": labels[0], "compared": labels[j], "pairs": n,
               "success_rate_reference": float(sa.mean()) if n else math.nan,
               "success_rate_compared": float(sb.mean()) if n else math.nan,
               "both_overtake": int((sa & sb).sum()), "only_reference": only_a,
               "only_compared": only_b, "mcnemar_p": mcnemar_p(only_a, only_b),
               "collision_runs_reference": int((a["outcome"].astype(str) == "collision").sum()),
               "collision_runs_compared": int((b["outcome"].astype(str) == "collision").sum())}
        for m in DIFF_METRICS:
            if m in a and m in b:
                d = (pd.to_numeric(b[m], errors="coerce") - pd.to_numeric(a[m], errors="coerce")).dropna()
                row[f"mean_diff_{m}"] = float(d.mean()) if len(d) else math.nan
        rows.append(row)
    return pd.DataFrame(rows)


def paired_of_batch(df: pd.DataFrame, meta_or_batch) -> pd.DataFrame | None:
    """paired_table of a runs table, from a Batch or a batch.json (its pair_by, pair_size and
    the varied values of the runs)."""
    pair_by = list(getattr(meta_or_batch, "pair_by", None) or
                   (meta_or_batch.get("pair_by", []) if isinstance(meta_or_batch, dict) else []))
    if not pair_by:
        return None
    if isinstance(meta_or_batch, dict):
        size = int(meta_or_batch.get("pair_size") or 1)
        first = df.sort_values("run").head(size)
        if not all(p in df for p in pair_by) or len(first) < size:
            return None
        labels = [", ".join(str(r[p]) for p in pair_by) for r in first.to_dict("records")]
    else:
        size = meta_or_batch.pair_size
        labels = [combo_label(c) for c in pair_values(meta_or_batch.vary, pair_by)]
    return paired_table(df, labels, size)
