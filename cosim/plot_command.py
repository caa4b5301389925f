"""`cosim plot DIR [--animate] [--animation-format gif|mp4] [--scenario FILE]`: every figure of a
run redrawn from its run files alone (docs/formats.md "The cosim command"), and the drawing that
`cosim run --plot` / `--animate` does at the end of a run."""
from __future__ import annotations

import sys
from pathlib import Path

from . import outdir
from .errors import InputError, OutputError, storage_problem
from .plot_data import load_run
from .run_options import PLANS_DETAIL, animation_file, check_animation_format
from .scenario import Scenario


def draw_run(out: Path, scenario: Scenario | None = None, figures: bool = True,
             animate: str | None = None, scenario_file: Path | None = None,
             figure_format: str = "png") -> list[Path]:
    """Draw the run of directory `out`: the figures in `figure_format` (png, pdf, svg) if
    `figures`, the animation in format `animate` ("gif", "mp4") if given; returns the files
    written."""
    return _draw(Path(out), load_run(out, scenario, scenario_file), figures, animate, figure_format)


def _draw(out: Path, data, figures: bool, animate: str | None, figure_format: str = "png") -> list[Path]:
    written: list[Path] = []
    if figures:
        from .plots import plot_run

        written += plot_run(out, data, figure_format)
    if animate:
        from .plot_animation import animate_run

        written.append(animate_run(out / animation_file(animate), data))
    return written


def _claim(d: Path, names: list[str]) -> None:
    """Record `names` in DIR's manifest; refuse where a file cosim did not write stands."""
    present = outdir.files_in(d)
    mine = outdir.owned(d, present)
    theirs = [n for n in names if n in present and n not in mine]
    if theirs:
        raise InputError(f"{d}: cosim plot would overwrite {', '.join(theirs)}, which cosim did "
                         f"not write; move them away first")
    outdir.Manifest(d).record(names)


def plot_command(args) -> int:
    d = Path(args.dir)
    fmt = args.animation_format if args.animate else None
    if fmt:
        check_animation_format(fmt)
    if not d.is_dir():
        raise InputError(f"{d}: not a directory")
    figure_format = getattr(args, "figure_format", "png")
    names = list(outdir.plot_files(figure_format)) + ([animation_file(fmt)] if fmt else [])
    with outdir.locked(d):            # not while a run writes there
        data = load_run(d, None, args.scenario)
        _claim(d, names)
        try:
            written = _draw(d, data, True, fmt, figure_format)
        except OSError as e:        # disk full: each figure is written whole or not at all
            raise OutputError(f"{d}: cannot write the figures: {storage_problem(e)}; the run's "
                              f"files are untouched") from e
    for f in written:
        print(f"wrote {f}", file=sys.stderr)
    if not (d / PLANS_DETAIL).is_file():
        print(f"{d}: no {PLANS_DETAIL}: planned paths and corridors are not drawn (cosim run "
              f"writes it with --plot, --animate or --plans-detail)", file=sys.stderr)
    return 0
