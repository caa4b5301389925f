"""The animation of a run (`cosim run --animate`, `cosim plot DIR --animate`; docs/formats.md
"Figures"): a window of road that follows the ego, with the ego's footprint and recent path, the
other vehicles' footprints (traffic.csv), and the latest plan from that moment on with its
corridor (plans_detail.parquet). Written by matplotlib's animation writers, frame by frame:
GIF through Pillow (PillowWriter), MP4 through ffmpeg (FFMpegWriter)."""
from __future__ import annotations

import math
import os
import secrets
from pathlib import Path

import numpy as np
from matplotlib import animation
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle

from .plot_data import RunData
from .plot_style import CLASS_COLOURS, CORRIDOR, EGO, PLAN, class_handles, footprints, lanes, plt

FPS = 10                    # frames per second of the animation
SPEED = 2.0                 # simulated seconds per second of animation
MAX_FRAMES = 1200           # a longer run is shown faster
BEHIND, AHEAD = 40.0, 140.0     # m of road shown behind and ahead of the ego
TRAIL = 8.0                 # s of the ego's path drawn behind it
DPI = 80


def frame_steps(data: RunData) -> np.ndarray:
    """The step indices (rows of trace.csv) shown, evenly spaced in time."""
    n = len(data.trace)
    period = max(SPEED / FPS, data.t_end / MAX_FRAMES)
    every = max(1, int(math.ceil(period / data.step - 1e-9)))
    return np.arange(0, n, every)


class _Frames:
    """Draws frame i of the animation on one figure."""

    def __init__(self, ax, data: RunData, steps: np.ndarray):
        self.ax, self.data, self.steps = ax, data, steps
        tr = data.trace
        self.t, self.x, self.y = tr.t.to_numpy(), tr.x.to_numpy(), tr.y.to_numpy()
        self.psi, self.mode = tr.psi.to_numpy(), tr["mode"].to_numpy()
        self.speed = np.hypot(tr.vx.to_numpy(), tr.vy.to_numpy())
        k = np.rint(data.traffic.t.to_numpy() / data.step).astype(np.int64)
        self.traffic = {s: g for s, g in data.traffic.groupby(k)} if len(k) else {}
        L, W = data.ego_size
        self.ego = Rectangle((0, 0), L, W, facecolor=EGO, edgecolor="black", lw=0.8, zorder=5,
                             rotation_point="center")
        ax.add_patch(self.ego)
        (self.trail,) = ax.plot([], [], color=EGO, lw=1.2, zorder=4)
        (self.plan,) = ax.plot([], [], color=PLAN, lw=1.4, zorder=3)
        self.temporary: list = []          # the artists of one frame only
        self.title = ax.set_title("", fontsize=9)

    def __call__(self, i: int):
        k = int(self.steps[i])
        ax, t, x, y = self.ax, self.t[k], self.x[k], self.y[k]
        for a in self.temporary:
            a.remove()
        self.temporary = []
        L, W = self.data.ego_size
        self.ego.set_xy((x - 0.5 * L, y - 0.5 * W))
        self.ego.set_angle(math.degrees(self.psi[k]))
        back = max(0, k - int(TRAIL / self.data.step))
        self.trail.set_data(self.x[back:k + 1], self.y[back:k + 1])
        g = self.traffic.get(k)
        if g is not None:
            for cls, h in g.groupby("cls", sort=False):
                c = footprints(h.x, h.y, h.length, h.width, CLASS_COLOURS[cls], alpha=0.85)
                self.temporary.append(ax.add_collection(c))
        p = self.data.plan_at(t)
        ahead = p is not None and p.traj["t"][-1] >= t
        if ahead:
            keep = p.traj["t"] >= t
            self.plan.set_data(p.traj["x"][keep], p.traj["y"][keep])
            cor = p.corridor
            if len(cor["x"]):
                self.temporary.append(ax.fill_between(cor["x"], cor["ymin"], cor["ymax"],
                                                      color=CORRIDOR, alpha=0.15, lw=0))
        else:
            self.plan.set_data([], [])
        ax.set_xlim(x - BEHIND, x + AHEAD)
        self.title.set_text(f"{self.data.name}    t = {t:5.1f} s    speed {self.speed[k]:4.1f} m/s"
                            f"    {self.mode[k]}")


def _save(fig, frames: _Frames, n: int, path: Path, writer) -> None:
    """Draw the n frames through the writer (each frame rendered once), atomically: into a
    temporary file with the same suffix (the writers choose the format from it) in the same
    directory, renamed into place."""
    tmp = path.with_name(f".{path.stem}.{secrets.token_hex(4)}{path.suffix}")
    try:
        with writer.saving(fig, str(tmp), DPI):
            for i in range(n):
                frames(i)
                writer.grab_frame()
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def animate_run(path: Path, data: RunData) -> Path:
    """The animation into `path`: GIF (Pillow) or MP4 (ffmpeg), by its suffix."""
    path = Path(path)
    w = data.lane_width
    fig, ax = plt.subplots(figsize=(8, 2.6))
    lanes(ax, w)
    ax.set_ylim(-w - 1.0, w + 1.0)
    ax.set_xlabel("X position (m)", fontsize=8)
    ax.set_ylabel("Y (m)", fontsize=8)
    ax.tick_params(labelsize=7)
    handles = [Patch(facecolor=EGO, edgecolor="black", label="ego"),
               Line2D([], [], color=PLAN, lw=1.4, label="latest plan"),
               Patch(facecolor=CORRIDOR, alpha=0.3, label="its corridor")]
    handles += class_handles(data.traffic.cls if len(data.traffic) else ())
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=7, frameon=False)
    steps = frame_steps(data)
    frames = _Frames(ax, data, steps)
    frames(0)                           # a title to lay the figure out with
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    fig.set_layout_engine("none")       # laid out once: else every frame is drawn twice
    writer = (animation.FFMpegWriter(fps=FPS) if path.suffix == ".mp4"
              else animation.PillowWriter(fps=FPS))
    try:
        _save(fig, frames, len(steps), path, writer)
    finally:
        plt.close(fig)
    return path
