"""What every figure of a run shares: matplotlib on its file back-end, colours by vehicle class
(cosim/plot_data.py), the road's lane lines, footprints, saving atomically. Imported only when a
figure is drawn."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.collections import PatchCollection  # noqa: E402
from matplotlib.patches import Patch, Rectangle  # noqa: E402

from .outputs import write_figure  # noqa: E402
from .plot_data import CLASSES  # noqa: E402

EGO = "tab:blue"
REFERENCE = "tab:red"
PLAN = "tab:orange"
CORRIDOR = "tab:green"
OVERTAKE_SHADE = "tab:orange"
CLASS_COLOURS = {"ahead": "tab:purple", "adjacent": "tab:olive", "oncoming": "tab:red",
                 "oncoming_in_ego_lane": "tab:brown"}
DPI = 120


def save(fig, path: Path, dpi: int = DPI) -> Path:
    """Write the figure to `path` atomically (cosim/outputs.py) and close it."""
    fig.tight_layout()
    write_figure(fig, path, dpi=dpi)
    plt.close(fig)
    return path


def lanes(ax, w: float) -> None:
    """The road edges (y = ±w) and the line between the lanes (y = 0) across the whole axes."""
    for y, style in ((-w, "-"), (0.0, "--"), (w, "-")):
        ax.axhline(y, ls=style, color="0.55", lw=0.8, zorder=0)


def footprints(x, y, length, width, colour, alpha=0.5, fill=True, lw=0.6) -> PatchCollection:
    """Axis-aligned footprints centred at (x, y): a collection to add to an axes."""
    rects = [Rectangle((a - 0.5 * L, b - 0.5 * W), L, W) for a, b, L, W in zip(x, y, length, width, strict=True)]
    return PatchCollection(rects, facecolor=colour if fill else "none", edgecolor=colour,
                           alpha=alpha, lw=lw)


def class_handles(present) -> list:
    """Legend entries for the vehicle classes in `present`, in the order of CLASSES."""
    return [Patch(facecolor=CLASS_COLOURS[c], alpha=0.6, label=CLASSES[c])
            for c in CLASSES if c in set(present)]
