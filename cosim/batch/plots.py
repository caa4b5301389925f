"""Figures of a batch: success rate against a varied parameter (Wilson 95 % band), a success map
over two numeric parameters, and the distributions of min TTC and time in the left lane.

Uses matplotlib's object API (no pyplot, no global backend change); every PNG is written
atomically, as PNG (the default), or PDF or SVG for papers.
"""
from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ..outputs import write_figure
from .tables import OUTCOMES, wilson_interval

MAX_LEVELS = 12      # a parameter with at most this many values is plotted per value, else binned
MAP_BINS = 8
OUTCOME_COLOURS = {"overtake": "tab:green", "no_overtake": "tab:blue", "aborted": "tab:orange",
                   "collision": "tab:red", "off_road": "tab:purple", "error": "tab:gray"}


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


def _save(fig: Figure, path: Path) -> Path:
    write_figure(fig, path, dpi=110, bbox_inches="tight")
    return path


def _is_numeric(s: pd.Series) -> bool:
    return pd.api.types.is_numeric_dtype(s) and not pd.api.types.is_bool_dtype(s)


def _levels(s: pd.Series, max_levels: int) -> tuple[pd.Series, list, list[str]]:
    """(level of each row, level positions, labels): values themselves, or quantile bins."""
    if _is_numeric(s) and s.nunique() > max_levels:
        binned = pd.qcut(s, q=max_levels, duplicates="drop")
        cats = list(binned.cat.categories)
        pos = [float(s[binned == c].mean()) for c in cats]
        return binned.cat.codes, pos, [f"{c.left:.4g}–{c.right:.4g}" for c in cats]
    values = sorted(s.dropna().unique(), key=lambda v: (str(type(v)), v))
    idx = {v: i for i, v in enumerate(values)}
    codes = s.map(lambda v: idx.get(v, -1))
    pos = [float(v) for v in values] if _is_numeric(s) else list(range(len(values)))
    return codes, pos, [f"{v:.4g}" if isinstance(v, float) else str(v) for v in values]


def success_by(df: pd.DataFrame, path: str, max_levels: int = MAX_LEVELS) -> pd.DataFrame:
    """Per level of `path`: x, label, runs, successes, rate, Wilson low and high."""
    codes, pos, labels = _levels(df[path], max_levels)
    ok = (df["outcome"].astype(str) == "overtake").to_numpy()
    rows = []
    for i, (x, lab) in enumerate(zip(pos, labels, strict=True)):
        m = (codes == i).to_numpy()
        n, k = int(m.sum()), int(ok[m].sum())
        if n == 0:
            continue
        lo, hi = wilson_interval(k, n)
        rows.append({"x": x, "label": lab, "runs": n, "successes": k, "rate": k / n, "low": lo, "high": hi})
    return pd.DataFrame(rows)


def plot_success_vs(df: pd.DataFrame, path: str, out: Path, fmt: str = "png") -> Path:
    t = success_by(df, path)
    fig = Figure(figsize=(6.4, 4.0))
    ax = fig.add_subplot()
    numeric = _is_numeric(df[path])
    x = t["x"].to_numpy(float) if numeric else np.arange(len(t))
    ax.fill_between(x, t["low"], t["high"], alpha=0.25, step=None, label="Wilson 95 %")
    ax.plot(x, t["rate"], "o-", label="success rate")
    for xi, r in zip(x, t.itertuples(), strict=True):
        ax.annotate(f"n={r.runs}", (xi, r.rate), textcoords="offset points", xytext=(0, 6),
                    ha="center", fontsize=7)
    if not numeric:
        ax.set_xticks(x, t["label"])
    ax.set_ylim(-0.02, 1.05)
    ax.set_xlabel(path)
    ax.set_ylabel("share of runs with an overtake")
    ax.set_title(f"success rate against {path}")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return _save(fig, Path(out) / f"success_vs_{_safe(path)}.{fmt}")


def plot_success_map(df: pd.DataFrame, px: str, py: str, out: Path, fmt: str = "png") -> Path:
    cx, posx, labx = _levels(df[px], MAP_BINS)
    cy, posy, laby = _levels(df[py], MAP_BINS)
    ok = (df["outcome"].astype(str) == "overtake").to_numpy()
    rate = np.full((len(posy), len(posx)), np.nan)
    count = np.zeros_like(rate, dtype=int)
    cxa, cya = cx.to_numpy(), cy.to_numpy()
    for j in range(len(posy)):
        for i in range(len(posx)):
            m = (cxa == i) & (cya == j)
            count[j, i] = int(m.sum())
            if count[j, i]:
                rate[j, i] = ok[m].mean()
    fig = Figure(figsize=(6.4, 5.0))
    ax = fig.add_subplot()
    im = ax.imshow(rate, origin="lower", aspect="auto", vmin=0, vmax=1, cmap="RdYlGn")
    for j in range(len(posy)):
        for i in range(len(posx)):
            if count[j, i]:
                ax.text(i, j, f"{rate[j, i]:.2f}\nn={count[j, i]}", ha="center", va="center", fontsize=6)
    ax.set_xticks(range(len(posx)), labx, rotation=45, ha="right", fontsize=7)
    ax.set_yticks(range(len(posy)), laby, fontsize=7)
    ax.set_xlabel(px)
    ax.set_ylabel(py)
    ax.set_title("success rate")
    fig.colorbar(im, ax=ax, label="share of runs with an overtake")
    return _save(fig, Path(out) / f"success_map_{_safe(px)}__{_safe(py)}.{fmt}")


def plot_distributions(df: pd.DataFrame, out: Path, fmt: str = "png") -> Path:
    fig = Figure(figsize=(10, 4.0))
    axes = fig.subplots(1, 2)
    outcome = df["outcome"].astype(str)
    for ax, col, xlabel in ((axes[0], "min_ttc_s", "min TTC (s)"),
                            (axes[1], "time_in_left_lane_s", "time in the left lane (s)")):
        v = pd.to_numeric(df[col], errors="coerce") if col in df else pd.Series(dtype=float)
        finite = v[np.isfinite(v)]
        if len(finite):
            bins = np.histogram_bin_edges(finite, bins=min(30, max(5, int(math.sqrt(len(finite))))))
            data, labels, colours = [], [], []
            for o in OUTCOMES:
                sel = finite[outcome[finite.index] == o]
                if len(sel):
                    data.append(sel.to_numpy())
                    labels.append(f"{o} ({len(sel)})")
                    colours.append(OUTCOME_COLOURS[o])
            ax.hist(data, bins=bins, stacked=True, label=labels, color=colours)
            ax.legend(fontsize=7)
        else:
            ax.text(0.5, 0.5, "no values", transform=ax.transAxes, ha="center")
        missing = int(v.isna().sum())
        ax.set_xlabel(xlabel + (f"; {missing} runs without a value" if missing else ""))
        ax.set_ylabel("runs")
        ax.grid(alpha=0.3)
    axes[0].set_title("min time to collision")
    axes[1].set_title("time in the left lane")
    return _save(fig, Path(out) / f"distributions.{fmt}")


def plot_driver_comparison(df: pd.DataFrame, path: str, out: Path, driver: str = "ego.driver",
                           fmt: str = "png") -> Path:
    """Success rate against `path`, one curve and Wilson band per driver (planner vs SUMO)."""
    fig = Figure(figsize=(6.4, 4.0))
    ax = fig.add_subplot()
    numeric = _is_numeric(df[path])
    _, _, all_labels = _levels(df[path], MAX_LEVELS)
    for name, g in df.groupby(df[driver].astype(str), sort=True):
        t = success_by(g, path)
        x = t["x"].to_numpy(float) if numeric else np.array([all_labels.index(l) for l in t["label"]])
        ax.fill_between(x, t["low"], t["high"], alpha=0.2)
        ax.plot(x, t["rate"], "o-", label=f"{name} (n={len(g)})")
    if not numeric:
        ax.set_xticks(range(len(all_labels)), all_labels)
    ax.set_xlabel(path)
    ax.set_ylabel("success rate (overtake)")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(title=driver, fontsize=8)
    ax.set_title(f"success rate per {driver}, Wilson 95 % bands")
    return _save(fig, Path(out) / f"compare_drivers_vs_{_safe(path)}.{fmt}")


def make_plots(df: pd.DataFrame, varied: Sequence[str], out_dir: Path,
               by: Sequence[str] | None = None, compare: str = "ego.driver",
               fmt: str = "png") -> list[Path]:
    """Every figure of a batch into out_dir, in format `fmt` (png, pdf, svg); returns the files
    written.

    `by` (cosim report --by): the success curves against those paths only (default: every
    varied path). When `compare` (ego.driver, or a paired path) takes several values, each
    curve is drawn once per value (one curve per driver), never mixing them."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = []
    paths = list(by) if by else list(varied)
    present = [p for p in paths if p in df.columns and df[p].notna().any()]
    split = compare in df.columns and df[compare].nunique() > 1
    for p in present:
        if split and p != compare:
            files.append(plot_driver_comparison(df, p, out, driver=compare, fmt=fmt))
        else:
            files.append(plot_success_vs(df, p, out, fmt))
    numeric = [p for p in present if _is_numeric(df[p]) and df[p].nunique() > 1]
    if len(numeric) >= 2 and not split:
        files.append(plot_success_map(df, numeric[0], numeric[1], out, fmt))
    files.append(plot_distributions(df, out, fmt))
    return files
