"""PNG figures of one run (`cosim run --plot`), after the report's Figures 10-11 and 17-25:
trajectory against its reference and the planner's corridor, longitudinal acceleration,
steering, longitudinal and lateral speed."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402


def _save(fig, path: Path) -> None:
    fig.tight_layout()
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    tmp.replace(path)


def _lanes(ax, w: float, x0: float, x1: float) -> None:
    for y, style in ((-w, "-"), (0.0, "--"), (w, "-")):
        ax.plot([x0, x1], [y, y], style, color="0.6", lw=0.8)


def plot_run(out: Path, scenario, trace: pd.DataFrame, plans, traffic: pd.DataFrame) -> list[Path]:
    w = scenario.road.lane_width
    written = []
    tracking = trace["mode"].eq("overtake")

    # 1. trajectory (report Fig. 17/22): y(x), the reference and the corridor of each plan
    fig, ax = plt.subplots(figsize=(10, 3.6))
    _lanes(ax, w, trace.x.min(), trace.x.max())
    for i, pl in enumerate(p for p in plans if p.accepted and p.trajectory is not None):
        tr = pl.trajectory
        ax.plot(tr.x, tr.y, color="tab:orange", lw=0.8, alpha=0.5,
                label="planned trajectories" if i == 0 else None)
        cor = pl.corridor
        if cor is not None:
            ax.fill_between(cor["x"], cor["ymin"], cor["ymax"], color="tab:green", alpha=0.08,
                            label="corridor [ymin, ymax]" if i == 0 else None)
    ref = trace.y_ref.where(tracking)
    ax.plot(trace.x, ref, color="tab:red", lw=1.6, ls="--", label="reference (tracked)")
    ax.plot(trace.x, trace.y, color="tab:blue", lw=1.2, label="ego (real)")
    ax.set_xlabel("X position (m)")
    ax.set_ylabel("Y position (m)")
    ax.set_ylim(-w - 0.5, w + 0.5)
    ax.set_title(f"{scenario.name}: trajectory")
    ax.legend(loc="upper right", fontsize=8)
    written.append(out / "trajectory.png")
    _save(fig, written[-1])

    # 2. inputs (Fig. 18/19, 23/24) and 3. inertial speeds (Fig. 20/21)
    c, s = np.cos(trace.psi), np.sin(trace.psi)
    written.append(_two_panels(out / "inputs.png", trace,
                               (trace.accel_cmd, "Acceleration (m/s²)", "Longitudinal acceleration (input)"),
                               (trace.steer_cmd, "Steering (rad)", "Steering (input)")))
    written.append(_two_panels(out / "speeds.png", trace,
                               (trace.vx * c - trace.vy * s, "Vx speed (m/s)", "Longitudinal speed"),
                               (trace.vx * s + trace.vy * c, "Vy speed (m/s)", "Lateral speed")))

    # 4. lateral position over time (Fig. 25) with the other vehicles' longitudinal gaps
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    a1.plot(trace.t, trace.y, color="tab:blue", label="ego (real)")
    a1.plot(trace.t, ref, color="tab:red", ls="--", label="reference")
    a1.set_ylabel("Y position (m)")
    a1.legend(fontsize=8)
    if len(traffic):
        ego_x = trace.set_index("t").x
        for vid, g in traffic.groupby("id", sort=True):
            dx = g.x.to_numpy() - ego_x.reindex(g.t).to_numpy()
            a2.plot(g.t, dx, lw=0.8, label=vid if traffic.id.nunique() <= 8 else None)
        if traffic.id.nunique() <= 8:
            a2.legend(fontsize=7)
    a2.set_ylabel("x − x_ego (m)")
    a2.set_xlabel("time (s)")
    a2.set_ylim(-300, 300)
    written.append(out / "timeline.png")
    _save(fig, written[-1])
    return written


def _two_panels(path: Path, trace: pd.DataFrame, top, bottom) -> Path:
    """Two signals against time, one above the other; each is (values, y label, title)."""
    fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for ax, (values, ylabel, title) in zip(axes, (top, bottom)):
        ax.plot(trace.t, values, color="tab:blue")
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        _shade_modes(ax, trace)
    axes[1].set_xlabel("time (s)")
    _save(fig, path)
    return path


def _shade_modes(ax, trace: pd.DataFrame) -> None:
    over = trace["mode"].eq("overtake").to_numpy()
    if not over.any():
        return
    t = trace.t.to_numpy()
    edges = np.flatnonzero(np.diff(np.r_[0, over.astype(int), 0]))
    for a, b in zip(edges[::2], edges[1::2]):
        ax.axvspan(t[a], t[b - 1], color="tab:orange", alpha=0.1)
