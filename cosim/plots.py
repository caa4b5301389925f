"""PNG figures of one run (`cosim run --plot`, `cosim plot DIR`), after the report's Figures
10-11 and 17-25, drawn from the run files alone (cosim/plot_data.py; docs/formats.md
"Figures"): trajectory.png (cosim/plot_trajectory.py), inputs.png, speeds.png, timeline.png and
spacetime.png (cosim/plot_spacetime.py)."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.artist import Artist
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from .plot_data import RunData
from .plot_spacetime import plot_spacetime
from .plot_style import CLASS_COLOURS, EGO, OVERTAKE_SHADE, REFERENCE, class_handles, plt, save
from .plot_trajectory import plot_trajectory

DISTINCT = 20               # vehicles drawn in colours of their own (tab20), beyond: by class


def plot_run(out: Path, data: RunData, fmt: str = "png") -> list[Path]:
    """Every figure of the run into directory `out`, in format `fmt` (png, pdf, svg); returns
    their paths."""
    out = Path(out)
    tr = data.trace
    c, s = np.cos(tr.psi), np.sin(tr.psi)
    return [
        plot_trajectory(out / f"trajectory.{fmt}", data),
        _two_panels(out / f"inputs.{fmt}", tr,
                    (tr.accel_cmd, "Acceleration (m/s²)", "Longitudinal acceleration (input)"),
                    (tr.steer_cmd, "Steering (rad)", "Steering (input)")),
        _two_panels(out / f"speeds.{fmt}", tr,
                    (tr.vx * c - tr.vy * s, "Vx speed (m/s)", "Longitudinal speed"),
                    (tr.vx * s + tr.vy * c, "Vy speed (m/s)", "Lateral speed")),
        plot_timeline(out / f"timeline.{fmt}", data),
        plot_spacetime(out / f"spacetime.{fmt}", data),
    ]


def _two_panels(path: Path, trace: pd.DataFrame, top, bottom) -> Path:
    """Two signals against time, one above the other; each is (values, y label, title)."""
    fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for ax, (values, ylabel, title) in zip(axes, (top, bottom), strict=True):
        ax.plot(trace.t, values, color=EGO, label="ego")
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        shaded = _shade_modes(ax, trace)
        handles: list[Artist] = [Line2D([], [], color=EGO, label="ego")]
        if shaded:
            handles.append(Patch(facecolor=OVERTAKE_SHADE, alpha=0.2, label="overtake mode"))
        ax.legend(handles=handles, fontsize=8, loc="best")
    axes[1].set_xlabel("time (s)")
    return save(fig, path)


def _shade_modes(ax, trace: pd.DataFrame) -> bool:
    """Shade the spans in overtake mode; True if there was one."""
    over = trace["mode"].eq("overtake").to_numpy()
    if not over.any():
        return False
    t = trace.t.to_numpy()
    edges = np.flatnonzero(np.diff(np.r_[0, over.astype(int), 0]))
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        ax.axvspan(t[a], t[b - 1], color=OVERTAKE_SHADE, alpha=0.1, lw=0)
    return True


def _natural(vid: str) -> list:
    """Sort key of a vehicle id: numbers as numbers (onc.2 before onc.10)."""
    return [(0, int(p), "") if p.isdigit() else (1, 0, p) for p in re.split(r"(\d+)", vid)]


def plot_timeline(path: Path, data: RunData) -> Path:
    """Report Fig. 25: the ego's y against t, and each vehicle's x − x_ego over the whole range
    of the data; up to DISTINCT vehicles in colours of their own, more by class."""
    tr, traffic = data.trace, data.traffic
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    a1.plot(tr.t, tr.y, color=EGO, label="ego (real)")
    a1.plot(tr.t, tr.y_ref.where(tr["mode"].eq("overtake")), color=REFERENCE, ls="--",
            label="reference (tracked)")
    a1.set_ylabel("Y position (m)")
    a1.legend(fontsize=8)
    a2.axhline(0.0, color="0.6", lw=0.8, label="ego")
    ids = sorted(traffic.id.unique(), key=_natural) if len(traffic) else []
    ego_x = tr.set_index("t").x
    own = len(ids) <= DISTINCT
    palette = plt.get_cmap("tab20")
    groups = dict(tuple(traffic.groupby("id", sort=False))) if ids else {}
    for i, vid in enumerate(ids):
        g = groups[vid]
        dx = g.x.to_numpy() - ego_x.reindex(g.t).to_numpy()
        # tab20 in pairs of a dark and a light shade: the dark ones first
        colour = palette((2 * i) % 20 + (i // 10) % 2) if own else CLASS_COLOURS[g.cls.iloc[0]]
        a2.plot(g.t, dx, lw=0.9, color=colour, label=vid if own else None)
    if own and ids:
        a2.legend(fontsize=7, ncol=max(1, len(ids) // 8), loc="best")
    elif ids:
        a2.legend(handles=class_handles(traffic.cls), fontsize=7, loc="best")
    a2.set_ylabel("x − x_ego (m)")
    a2.set_xlabel("time (s)")
    a1.set_title(f"{data.name}: lateral position and the other vehicles' distance")
    return save(fig, path)
