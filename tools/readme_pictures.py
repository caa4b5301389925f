"""Regenerate the README's pictures in docs/img/ from the bundled seed scenarios.

Each scenario is run with `cosim run --plot` (seed-oncoming-car also with `--animate`) into a
temporary directory; the figures are then made small with Pillow (scaled down, 256 colours) and
the animation trimmed to the overtake (its first 20 s, every other frame, so it plays at 4x real
time). Usage: `.venv/bin/python tools/readme_pictures.py` (about a minute).
"""
from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from PIL import Image

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from cosim.cli import main  # noqa: E402

IMG = ROOT / "docs" / "img"
SEEDS = ["seed_single_reoptimisation", "seed_multiple_reoptimisation", "seed_infinite_time",
         "seed_oncoming_car"]
FIGURES = {"seed_oncoming_car": ["trajectory", "spacetime", "timeline"]}   # default: trajectory
WIDTH = 900             # px of a figure
GIF_WIDTH = 560         # px of the animation
GIF_UNTIL = 20.0        # s of the run the animation shows
GIF_EVERY = 2           # keep every n-th frame


def small_png(src: Path, dst: Path, width: int = WIDTH) -> None:
    with Image.open(src) as im:
        im = im.convert("RGB")
        im.thumbnail((width, width * 10), Image.LANCZOS)
        im.quantize(256, method=Image.Quantize.MEDIANCUT).save(dst, optimize=True)


def small_gif(src: Path, dst: Path, frame_s: float) -> None:
    frames = []
    with Image.open(src) as im:
        duration = im.info.get("duration", 100)
        for i in range(0, min(im.n_frames, int(GIF_UNTIL / frame_s) + 1), GIF_EVERY):
            im.seek(i)
            f = im.convert("RGB")
            f.thumbnail((GIF_WIDTH, GIF_WIDTH), Image.LANCZOS)
            frames.append(f.quantize(128, method=Image.Quantize.MAXCOVERAGE, dither=Image.Dither.NONE))
    frames[0].save(dst, save_all=True, append_images=frames[1:], duration=duration, loop=0,
                   optimize=True)


def main_() -> int:
    from cosim.plot_animation import FPS, SPEED

    IMG.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        for name in SEEDS:
            out = Path(tmp) / name
            extra = ["--animate"] if name == "seed_oncoming_car" else []
            args = ["run", str(ROOT / "scenarios" / f"{name}.yaml"), "--out", str(out), "--plot"]
            if main(args + extra) != 0:
                return 1
            for fig in FIGURES.get(name, ["trajectory"]):
                small_png(out / f"{fig}.png", IMG / f"{name}_{fig}.png")
            if extra:
                small_gif(out / "animation.gif", IMG / "seed_overtake.gif", SPEED / FPS)
    for f in sorted(IMG.iterdir()):
        print(f"{f.relative_to(ROOT)}: {f.stat().st_size / 1000:.0f} kB")
    return 0


if __name__ == "__main__":
    sys.exit(main_())
