"""trajectory.png (report Fig. 17/22): y against x of the ego with the tracked reference, the
accepted plans and their corridors (plans_detail.parquet), and every surrounding vehicle as its
footprint along its path (traffic.csv), with the ego's footprint at the same instants, so that
who was where when can be read off (docs/formats.md "Figures")."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from .plot_data import RunData
from .plot_style import (
    CLASS_COLOURS,
    CORRIDOR,
    EGO,
    PLAN,
    REFERENCE,
    class_handles,
    footprints,
    lanes,
    plt,
    save,
)

FOOTPRINT_EVERY = 2.0       # s between two footprints of a vehicle
MARGIN = 20.0               # m beyond the drawn paths


def _every(t: np.ndarray, step: float, period: float = FOOTPRINT_EVERY) -> np.ndarray:
    """Rows at whole multiples of `period` (on the run's step grid)."""
    k = np.rint(t / step).astype(np.int64)
    return k % max(1, int(round(period / step))) == 0


def _plans(ax, data: RunData) -> float:
    """The accepted plans up to the run's end (later parts were never driven) and their
    corridors; returns the largest x drawn."""
    x_hi = -np.inf
    for p in data.plans or ():
        tr = p.traj
        keep = tr["t"] <= data.t_end + 1e-9
        if keep.any():
            ax.plot(tr["x"][keep], tr["y"][keep], color=PLAN, lw=0.8, alpha=0.5)
            x_hi = max(x_hi, float(tr["x"][keep].max()))
        cor = p.corridor
        if len(cor["x"]):
            inside = cor["x"] <= x_hi + 1e-9
            ax.fill_between(cor["x"][inside], cor["ymin"][inside], cor["ymax"][inside],
                            color=CORRIDOR, alpha=0.06, lw=0)
    return x_hi


def plot_trajectory(path: Path, data: RunData) -> Path:
    tr, w = data.trace, data.lane_width
    fig, ax = plt.subplots(figsize=(12, 3.8))
    lanes(ax, w)
    x_hi = max(float(tr.x.max()), _plans(ax, data))
    x_lo = float(tr.x.min())
    lim = (x_lo - MARGIN, x_hi + MARGIN)
    # footprints every second: the ego's outlined, the others filled by class
    at = _every(tr.t.to_numpy(), data.step)
    L, W = data.ego_size
    ax.add_collection(footprints(tr.x[at], tr.y[at], [L] * int(at.sum()), [W] * int(at.sum()),
                                 EGO, alpha=0.6, fill=False))
    traffic = data.traffic
    if len(traffic):
        sel = traffic[_every(traffic.t.to_numpy(), data.step)
                      & traffic.x.between(lim[0], lim[1])]
        for cls, g in sel.groupby("cls", sort=False):
            ax.add_collection(footprints(g.x, g.y, g.length, g.width, CLASS_COLOURS[cls], 0.45))
    tracking = tr["mode"].eq("overtake")
    ax.plot(tr.x, tr.y_ref.where(tracking), color=REFERENCE, lw=1.6, ls="--")
    ax.plot(tr.x, tr.y, color=EGO, lw=1.2)
    handles = [Line2D([], [], color=EGO, lw=1.2, label="ego (real)"),
               Line2D([], [], color=REFERENCE, lw=1.6, ls="--", label="reference (tracked)"),
               Patch(facecolor="none", edgecolor=EGO, label=f"ego every {FOOTPRINT_EVERY:g} s")]
    if data.plans:
        handles += [Line2D([], [], color=PLAN, lw=0.8, label="planned trajectories"),
                    Patch(facecolor=CORRIDOR, alpha=0.25, label="corridor [ymin, ymax]")]
    handles += class_handles(traffic.cls if len(traffic) else ())
    ax.set_xlim(*lim)
    ax.set_ylim(-w - 0.6, w + 0.6)
    ax.set_xlabel("X position (m)")
    ax.set_ylabel("Y position (m)")
    note = "" if data.plans is not None else " (no plans_detail.parquet: plans not drawn)"
    ax.set_title(f"{data.name}: trajectory; other vehicles every {FOOTPRINT_EVERY:g} s{note}")
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
    return save(fig, path)
