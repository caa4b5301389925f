"""spacetime.png: x against t of the ego and of every vehicle within its sensor range
(traffic.csv), each segment coloured by the vehicle's lane and direction (cosim/plot_data.py),
so that a pass, an oncoming car and the gap it leaves can be seen at once (docs/formats.md
"Figures")."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.lines import Line2D

from .plot_data import RunData
from .plot_style import CLASS_COLOURS, class_handles, plt, save


def _segments(data: RunData) -> tuple[np.ndarray, list]:
    """Line segments between consecutive samples of each vehicle (none across a gap in its
    record, where it was out of the sensor range), and their colours."""
    g = data.traffic.sort_values(["id", "t"], kind="stable")
    ids, t, x, cls = g.id.to_numpy(), g.t.to_numpy(), g.x.to_numpy(), g.cls.to_numpy()
    k = np.flatnonzero((ids[1:] == ids[:-1]) & (np.diff(t) <= 1.5 * data.step + 1e-9))
    segs = np.stack([np.c_[t[k], x[k]], np.c_[t[k + 1], x[k + 1]]], axis=1)
    return segs, [CLASS_COLOURS[c] for c in cls[k]]


def plot_spacetime(path: Path, data: RunData) -> Path:
    fig, ax = plt.subplots(figsize=(8, 5.5))
    tr = data.trace
    if len(data.traffic):
        segs, colours = _segments(data)
        ax.add_collection(LineCollection(list(segs), colors=colours, lw=1.0))
    ax.plot(tr.t, tr.x, color="black", lw=2.0)
    over = tr["mode"].eq("overtake")
    ax.plot(tr.t.where(over), tr.x.where(over), color="tab:orange", lw=2.0)
    handles = [Line2D([], [], color="black", lw=2.0, label="ego"),
               Line2D([], [], color="tab:orange", lw=2.0, label="ego, overtake mode")]
    handles += class_handles(data.traffic.cls if len(data.traffic) else ())
    ax.autoscale()
    ax.set_xlim(0.0, max(data.t_end, data.step))
    ax.set_xlabel("time (s)")
    ax.set_ylabel("X position (m)")
    ax.set_title(f"{data.name}: x against t (vehicles within the sensor range)")
    ax.legend(handles=handles, fontsize=8, loc="best")
    return save(fig, path)
