"""Figures of a search (docs/formats.md "Search results"): the objective over the search, and
the failure region over the two most influential varied paths (Optuna's PED-ANOVA importance
for reaching the lowest values; without one, the first two paths). matplotlib's object API, each
PNG written atomically (as cosim/batch/plots.py)."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ..batch.plots import _save
from . import objective
from .search_dir import plot_files
from .search_file import Search


def _values(df: pd.DataFrame, key: str) -> np.ndarray:
    return np.array([objective.value_of(r, key) if objective.value_of(r, key) is not None else math.nan
                     for r in df.to_dict("records")], dtype=float)


def objective_plot(df: pd.DataFrame, search: Search, path: Path) -> Path:
    """The objective of each run against the run, collisions marked, and the worst so far."""
    key = search.objective
    df = df.sort_values("run")
    v, runs = _values(df, key), df["run"].to_numpy()
    fail = (df["outcome"] == objective.FAILURE).to_numpy()
    fig = Figure(figsize=(7.5, 4.2))
    ax = fig.add_subplot()
    ax.plot(runs[~fail], v[~fail], "o", ms=4, color="tab:blue", alpha=0.7, label="run")
    if fail.any():
        low = (np.nanmin(v) if search.sign > 0 else np.nanmax(v)) if np.isfinite(v).any() else 0.0
        ax.plot(runs[fail], np.where(np.isfinite(v[fail]), v[fail], low), "x", ms=8, mew=2,
                color="tab:red", label="collision")
    worst, best = [], (1, math.inf)
    for f, x in zip(fail, v, strict=True):                      # the rank key of the worst run so far
        k = (0 if f else 1, search.sign * x if np.isfinite(x) else math.inf)
        best = min(best, k)
        worst.append(search.sign * best[1] if math.isfinite(best[1]) else math.nan)
    ax.step(runs, worst, where="post", color="black", lw=1.2, label="worst so far")
    if search.startup_trials:
        ax.axvline(search.startup_trials - 0.5, color="gray", ls=":", lw=1, label="end of random start")
    ax.set_xlabel("run (trial)")
    ax.set_ylabel(key)
    ax.set_title(f"{search.batch.name}: {search.sampler} search, {search.sense[:-1]}ing {key}")
    ax.legend(fontsize=8, loc="best")
    ax.grid(alpha=0.3)
    return _save(fig, path)


def region_plot(df: pd.DataFrame, search: Search, importance: dict[str, float], path: Path) -> Path:
    """The runs over the two most influential varied paths, coloured by the objective;
    collisions as red crosses, the worst run as a star."""
    paths = [p for p in importance if p in df] or list(search.batch.vary)
    paths = (paths + [p for p in search.batch.vary if p not in paths])[:2]
    key = search.objective
    ok = df[df["outcome"] != "error"]
    v = _values(ok, key)
    fail = (ok["outcome"] == objective.FAILURE).to_numpy()
    x = pd.to_numeric(ok[paths[0]], errors="coerce").to_numpy()
    y = (pd.to_numeric(ok[paths[1]], errors="coerce").to_numpy() if len(paths) > 1 else v)
    fig = Figure(figsize=(6.8, 5.2))
    ax = fig.add_subplot()
    cmap = "viridis_r" if search.sign > 0 else "viridis"            # the worst values yellow
    sc = ax.scatter(x[~fail], y[~fail], c=v[~fail], cmap=cmap, s=28, edgecolors="none")
    fig.colorbar(sc, ax=ax, label=key)
    if fail.any():
        ax.scatter(x[fail], y[fail], marker="x", color="tab:red", s=60, linewidths=2, label="collision")
    ranked = objective.ranked(ok.to_dict("records"), key, search.sign)
    if ranked:
        w = ranked[0]
        wv = objective.value_of(w, key)
        wy: Any = w[paths[1]] if len(paths) > 1 else (math.nan if wv is None else wv)   # as x, y above
        ax.scatter([w[paths[0]]], [wy], marker="*", s=260, facecolors="none", edgecolors="black",
                   linewidths=1.5, label=f"worst (run {int(w['run'])})")
    imp = ", ".join(f"{p} {importance[p]:.2f}" for p in paths if p in importance)
    ax.set_xlabel(paths[0])
    ax.set_ylabel(paths[1] if len(paths) > 1 else key)
    ax.set_title("failure region" + (f" (importance: {imp})" if imp else ""), fontsize=9)
    ax.legend(fontsize=8, loc="best")
    ax.grid(alpha=0.3)
    return _save(fig, path)


def make_plots(out: Path, search: Search, df: pd.DataFrame, importance: dict[str, float],
               fmt: str = "png") -> list[Path]:
    """The search's figures in format `fmt` (png, pdf, svg); returns their paths."""
    (Path(out) / "plots").mkdir(exist_ok=True)
    objective, region = plot_files(fmt)
    return [objective_plot(df, search, Path(out) / objective),
            region_plot(df, search, importance, Path(out) / region)]
