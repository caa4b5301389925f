"""The `cosim` command (docs/formats.md "The cosim command").

Exit status: 0 the command did its job (whatever the runs' outcomes), 2 invalid input or usage
(the message names the file and field, no traceback), 1 an unexpected failure.
"""
from __future__ import annotations

import argparse
import gc
import os
import sys
import traceback
from pathlib import Path

from . import stop_signals
from .errors import InputError, OutputError
from .outdir import FIGURE_FORMATS


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):   # usage errors: exit 2, one line, no traceback
        self.print_usage(sys.stderr)
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        raise SystemExit(2)



def _engine_options(p: argparse.ArgumentParser, workers: str, scheduler: str, resume: str) -> None:
    """The options of a command that runs many runs on an engine (batch, search, estimate)."""
    p.add_argument("--workers", type=int, default=None, help=workers)
    p.add_argument("--scheduler", default=None, help=scheduler)
    p.add_argument("--resume", action="store_true", help=resume)
    p.add_argument("--force", action="store_true", help="start over in a non-empty output directory")
    p.add_argument("--run-timeout", type=float, default=600.0, help="seconds before a run is killed")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="cosim", description="Autonomous-overtaking co-simulation with SUMO.")
    p.add_argument("--version", action=_VersionAction, nargs=0, help="show the version and exit")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    _add_run(sub)

    b = sub.add_parser("batch", help="many randomised runs of a scenario family")
    b.add_argument("batch", type=Path, help="the batch file (YAML, docs/formats.md)")
    b.add_argument("--out", type=Path, default=None, help="output directory (default runs/<batch name>)")
    _engine_options(b, "local worker processes (default: the CPUs this process may use); not with --scheduler",
                    "address of a Dask distributed scheduler (its workers run the batch)",
                    "skip runs already in the output directory")
    b.add_argument("--shard", default=None, metavar="K/N",
                   help="run only shard K of N (one job of a job array); `cosim merge` joins them")
    b.add_argument("--dry-run", action="store_true",
                   help="plan and check every run, list the first ones, run and write nothing")

    m = sub.add_parser("merge", help="merge batch directories (the shards of one batch) into one")
    m.add_argument("out", type=Path, help="the new batch directory")
    m.add_argument("dirs", type=Path, nargs="+", help="the batch directories to merge")
    m.add_argument("--force", action="store_true", help="overwrite what cosim wrote in OUT")

    _add_report(sub)

    se = sub.add_parser("search", help="an optimiser's search for the worst runs of a scenario family")
    se.add_argument("search", type=Path, help="the search file (YAML, docs/formats.md)")
    se.add_argument("--out", type=Path, default=None, help="output directory (default runs/<search name>)")
    _engine_options(se, "local worker processes, and trials asked together (default: the CPUs this process may use)",
                    "address of a Dask distributed scheduler",
                    "continue the search in the output directory")
    _figure_format(se)

    es = sub.add_parser("estimate", help="failure probability of a search's family, by importance sampling")
    es.add_argument("dir", type=Path, help="a search directory")
    es.add_argument("--runs", type=int, required=True, help="runs drawn around the failures found")
    th = es.add_mutually_exclusive_group()
    th.add_argument("--below", type=float, default=None,
                    help="also count a run whose objective is below this value as failed (a minimising search)")
    th.add_argument("--above", type=float, default=None,
                    help="also count a run whose objective is above this value as failed (a maximising search)")
    es.add_argument("--out", type=Path, default=None, help="output directory (default DIR/estimate)")
    _engine_options(es, "local worker processes (default: the CPUs this process may use)",
                    "address of a Dask distributed scheduler",
                    "continue the estimate in the output directory")

    pl = sub.add_parser("plot", help="redraw the figures of a run directory from its files")
    pl.add_argument("dir", type=Path, help="a run directory (cosim run --out)")
    pl.add_argument("--animate", action="store_true", help="also write the animation")
    pl.add_argument("--animation-format", choices=["gif", "mp4"], default="gif")
    _figure_format(pl)
    pl.add_argument("--scenario", type=Path, default=None,
                    help="the run's scenario file (default DIR/scenario.yaml)")

    v = sub.add_parser("validate", help="check scenario, batch and search files, print every problem")
    v.add_argument("files", type=Path, nargs="+", help="scenario, batch or search files")

    sc = sub.add_parser("schema", help="print the JSON schema of scenario or batch files (editors)")
    sc.add_argument("kind", nargs="?", choices=["scenario", "batch"], default="scenario",
                    help="which file's schema (default scenario)")
    return p


def _figure_format(p: argparse.ArgumentParser) -> None:
    p.add_argument("--figure-format", choices=FIGURE_FORMATS, default="png",
                   help="the figures' format: png, or pdf and svg (vector, for papers); default png")


def _add_run(sub) -> None:
    """`cosim run SCENARIO [options]`."""
    r = sub.add_parser("run", help="one closed-loop run of a scenario file")
    r.add_argument("scenario", type=Path, help="the scenario file (YAML, docs/formats.md)")
    r.add_argument("--set", action="append", default=None, metavar="PATH=VALUE", dest="overrides",
                   help="override a scenario key by its dotted path, as a batch's vary does "
                        "(repeatable), e.g. --set simulation.seed=7 --set traffic.lead.speed=14")
    r.add_argument("--out", type=Path, default=None, help="output directory (default runs/<name>)")
    r.add_argument("--plot", action="store_true", help="write the figures of the run")
    _figure_format(r)
    r.add_argument("--driver", choices=["planner", "sumo"], default=None,
                   help="override ego.driver")
    r.add_argument("--force", action="store_true", help="write into a non-empty output directory")
    r.add_argument("--animate", action="store_true",
                   help="write an animation that follows the ego (animation.gif)")
    r.add_argument("--animation-format", choices=["gif", "mp4"], default="gif",
                   help="gif (Pillow) or mp4 (needs ffmpeg); default gif")
    r.add_argument("--plans-detail", action="store_true",
                   help="write plans_detail.parquet, the plans and corridors that `cosim plot` "
                        "draws (implied by --plot and --animate)")
    r.add_argument("--sumo-outputs", action="store_true",
                   help="write SUMO's fcd.xml, the network, routes and run.sumocfg: "
                        "sumo-gui -c DIR/run.sumocfg replays the run")
    r.add_argument("--sumo-arg", action="append", default=None, metavar="NAME=VALUE",
                   help="pass an option to SUMO, from a known list (repeatable), e.g. "
                        "tripinfo-output=tripinfo.xml")


def _add_report(sub) -> None:
    """`cosim report DIR [options]`."""
    rep = sub.add_parser("report", help="summary tables of a batch directory")
    rep.add_argument("dir", type=Path, help="a batch output directory (cosim batch --out)")
    rep.add_argument("--by", action="append", default=None, metavar="PATH",
                     help="group by this varied path (repeatable)")
    rep.add_argument("--bins", type=int, default=None, metavar="N",
                     help="a continuous --by value (more than 12 distinct values) is grouped into "
                          "N equal-width intervals (default 8; 0: one group per value)")
    rep.add_argument("--columns", action="append", default=None, metavar="KEY,...",
                     help="the summary columns to show, by key (repeatable or comma-separated; "
                          "'all': every column); default: the main ones")
    rep.add_argument("--format", choices=["markdown", "csv", "latex", "json", "parquet"],
                     default="markdown",
                     help="markdown and latex: headers with units, rounded; csv, json, parquet: "
                          "the column keys (parquet needs --output)")
    rep.add_argument("--output", "-o", type=Path, default=None, metavar="FILE",
                     help="write the table to FILE (the comparison and paired tables, if any, "
                          "to FILE-comparison and FILE-paired) instead of stdout")
    rep.add_argument("--plot", action="store_true",
                     help="write plots into DIR/plots (of the --by paths if given; one curve "
                          "per driver when ego.driver varies)")
    _figure_format(rep)
    rep.add_argument("--sensitivity", action="store_true",
                     help="also the partial rank correlation of each numeric varied path with "
                          "success, min TTC, min gap and time in the left lane (PRCC, p-values)")


class _VersionAction(argparse.Action):
    """--version, with the installed version looked up (importlib.metadata reads the installed
    distributions) only when asked for, not at every command's start."""

    def __call__(self, parser, namespace, values, option_string=None):
        from .provenance import describe

        rev = describe()
        print(f"{parser.prog} {_version()}" + (f" ({rev})" if rev else ""))
        parser.exit()


def _version() -> str:
    try:
        from importlib.metadata import version
        return version("overtake-cosim")
    except Exception:   # noqa: BLE001 - not installed (a source tree on sys.path)
        return "unknown"


def _print_summary(summary: dict, out: Path) -> None:
    keys = ["outcome", "overtakes", "collisions", "sumo_collisions", "min_gap_m", "min_ttc_s",
            "time_in_left_lane_s", "max_abs_steer_rad", "max_abs_accel_mps2",
            "rms_tracking_error_m", "plans", "plan_failures", "plan_ms_median", "sim_time_s",
            "wall_time_s"]
    print(f"scenario {summary.get('scenario')}: {summary.get('outcome')}")
    for k in keys[1:]:
        print(f"  {k:24s} {summary.get(k)}")
        if k == "sumo_collisions" and summary.get("collision_kind"):
            print(f"  {'first collision':24s} {summary['collision_kind']} with "
                  f"{summary['collision_with']} at t = {summary['collision_t_s']} s, "
                  f"relative speed {summary['collision_rel_speed_mps']} m/s")
    if summary.get("error"):
        print(f"  error: {summary['error']}")
    print(f"  files in {out}")


def cmd_run(args) -> int:
    from .run_command import run_file
    from .run_options import run_options

    res = run_file(args.scenario, args.out, overrides=getattr(args, "overrides", None) or [],
                   driver=args.driver, force=args.force, options=run_options(args))
    _print_summary(res.summary, res.out_dir)
    return 0


def cmd_validate(args) -> int:
    from .validate import validate_file

    problems: list[str] = []
    for f in args.files:
        found = validate_file(f)
        problems += found
        if not found:
            print(f"{f}: ok")
    for msg in problems:
        print(msg, file=sys.stderr)
    return 2 if problems else 0


def _start_local_workers_early(args) -> None:
    """A command that runs on local workers starts their fork server before importing its own
    modules (pandas, the batch file's checks): the server's imports overlap them
    (docs/cosim.md "Batch engine and start-up")."""
    if not getattr(args, "scheduler", None):
        from .batch.local_engine import start_fork_server
        start_fork_server()


def cmd_batch(args) -> int:
    if not getattr(args, "dry_run", False):
        _start_local_workers_early(args)
    from .batch.command import batch_command

    return batch_command(args)


def cmd_merge(args) -> int:
    from .batch.command import merge_command

    return merge_command(args)


def cmd_report(args) -> int:
    from .batch.report import report_command

    return report_command(args)


def cmd_search(args) -> int:
    # the search starts its local workers itself, once its file is checked
    from .search.command import search_command

    return search_command(args)


def cmd_estimate(args) -> int:
    # the estimate starts its local workers itself, once its directory is checked
    from .search.command import estimate_command

    return estimate_command(args)


def cmd_plot(args) -> int:
    from .plot_command import plot_command

    return plot_command(args)


def cmd_schema(args) -> int:
    from .schema import schema_text

    sys.stdout.write(schema_text(args.kind))
    return 0


COMMANDS = {"run": cmd_run, "validate": cmd_validate, "batch": cmd_batch, "merge": cmd_merge,
            "report": cmd_report, "plot": cmd_plot, "schema": cmd_schema, "search": cmd_search,
            "estimate": cmd_estimate}


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except InputError as e:
        for msg in e.problems:
            print(msg, file=sys.stderr)
        return 2
    except OutputError as e:     # disk full and the like: not a failure of the run
        print(e, file=sys.stderr)
        return 1
    except KeyboardInterrupt:      # Ctrl-C, or SIGTERM once stop_signals.install() ran
        print(stop_signals.reason(), file=sys.stderr)
        return stop_signals.exit_status()
    except BrokenPipeError:   # output piped into `head` and the like: not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception:   # noqa: BLE001
        traceback.print_exc()
        return 1


def entry() -> int:
    """The `cosim` command's process (`python -m cosim` and the console script): main, then an
    exit without the interpreter's final garbage collections over every object of the loaded
    libraries (gc.freeze: they cost about 0.2 s at the end of each `cosim run`,
    bench/bench_startup.py). Every file the commands write is closed by then, and what is still
    alive is freed by reference counting as usual.

    Pydantic's plugins are off unless PYDANTIC_DISABLE_PLUGINS is set otherwise: looking for
    them reads the metadata of every installed distribution when the first model is built (about
    20 ms of each command here, more in a large environment), and the command has no use for
    them (docs/cosim.md "Batch engine and start-up").

    SIGTERM (a cluster's scheduler, `timeout`, systemd) raises KeyboardInterrupt as Ctrl-C does
    (cosim/stop_signals.py)."""
    os.environ.setdefault("PYDANTIC_DISABLE_PLUGINS", "__all__")
    stop_signals.install()         # SIGTERM stops a batch as Ctrl-C does, keeping its runs
    code = main()
    gc.freeze()
    return code


if __name__ == "__main__":
    sys.exit(entry())
