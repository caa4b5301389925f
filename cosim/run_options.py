"""What `cosim run` writes beyond the run files, and the names of every file it writes in the run
directory (its manifest, cosim/outdir.py; docs/formats.md "The cosim command" and "Run files")."""
from __future__ import annotations

from dataclasses import dataclass, field

from .errors import InputError
from .outdir import FIGURE_FORMATS, RUN_FILES, plot_files
from .sumo_args import SumoArgs, parse_sumo_args
from .sumo_outputs import SUMO_FILES

SCENARIO_COPY = "scenario.yaml"        # the scenario file as run (what `cosim plot` reads)
PLANS_DETAIL = "plans_detail.parquet"  # cosim/plan_detail.py (which imports pyarrow)
ANIMATION_FORMATS = ("gif", "mp4")


def animation_file(fmt: str) -> str:
    return f"animation.{fmt}"


@dataclass(frozen=True)
class RunOptions:
    plot: bool = False                  # the figures
    figure_format: str = "png"          # their format: png, pdf or svg (outdir.FIGURE_FORMATS)
    animate: str | None = None          # "gif" or "mp4": the animation, None: none
    plans_detail: bool = False          # plans_detail.parquet without figures
    sumo_outputs: bool = False          # fcd.xml and the replay files
    sumo_args: SumoArgs = field(default_factory=SumoArgs)

    @property
    def keeps_plans(self) -> bool:
        """Whether the run writes plans_detail.parquet: the figures and the animation draw it."""
        return self.plot or self.animate is not None or self.plans_detail

    def files(self) -> tuple[str, ...]:
        """Every file the run may write in its directory (for the manifest)."""
        names = [*RUN_FILES, SCENARIO_COPY]
        if self.keeps_plans:
            names.append(PLANS_DETAIL)
        if self.sumo_outputs:
            names += SUMO_FILES
        names += self.sumo_args.files
        if self.plot:
            names += plot_files(self.figure_format)
        if self.animate:
            names.append(animation_file(self.animate))
        return tuple(names)


def check_animation_format(fmt: str) -> None:
    """MP4 needs ffmpeg (matplotlib's FFMpegWriter runs it); refuse before anything runs."""
    if fmt == "mp4":
        from matplotlib import animation

        if not animation.writers.is_available("ffmpeg"):
            raise InputError("--animation-format mp4: ffmpeg is not installed (matplotlib's "
                             "FFMpegWriter runs it); install ffmpeg or use gif")


def run_options(args) -> RunOptions:
    """The options of `cosim run` from its parsed arguments; raises InputError for bad ones."""
    every = [RunOptions(plot=True, figure_format=fmt, animate="gif", plans_detail=True, sumo_outputs=True)
             for fmt in FIGURE_FORMATS]
    reserved = tuple(n for opts in every for n in opts.files()) + (animation_file("mp4"),)
    sumo_args = parse_sumo_args(getattr(args, "sumo_arg", None), reserved)
    animate = getattr(args, "animation_format", "gif") if getattr(args, "animate", False) else None
    if animate:
        check_animation_format(animate)
    return RunOptions(plot=bool(args.plot), figure_format=getattr(args, "figure_format", "png"),
                      animate=animate,
                      plans_detail=bool(getattr(args, "plans_detail", False)),
                      sumo_outputs=bool(getattr(args, "sumo_outputs", False)), sumo_args=sumo_args)
