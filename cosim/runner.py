"""One closed-loop run of a scenario: the network, SUMO and its traffic, the ego agent, the
loop, the summary and the run files (docs/formats.md "Run files")."""
from __future__ import annotations

import errno
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

from ego.driver import EgoDriver
from ego.types import EgoState, PlanResult
from ego.vehicle import VehicleParams, vehicle_params
from sumo_net import build_network

from . import outputs
from .ego_agent import EgoAgent
from .errors import OutputError, storage_problem
from .loop import ClosedLoop
from .plan_record import PlanRecord
from .planner_agent import PlannerAgent
from .recorder import RunEnd, RunRecorder, failed_summary
from .referee import Referee
from .run_options import PLANS_DETAIL, RunOptions
from .scenario import Scenario
from .startup import EGO_TYPE, add_traffic, insertion_refusals, make_reactions, plan_traffic
from .sumo_agent import SumoAgent
from .sumo_log import SumoLog
from .sumo_outputs import SumoOutputs
from .sumo_sim import SumoSim
from .trace_log import TraceLog
from .traffic_log import TrafficLog

if TYPE_CHECKING:
    from ego.planner.config import PlannerConfig
    from ego.planner.planner import OvertakePlanner


def make_planner(s: Scenario, params: VehicleParams) -> tuple[OvertakePlanner, PlannerConfig]:
    """The run's planner (the QP planner, or the class of `planner.class`) and the planner
    configuration (whose replan_period says when it is called)."""
    cfg = s.planner.config()
    if cfg.scope.detection_range > s.ego.sensor_range:
        # the planner sees only the subscription: it must not take the road between the sensor
        # range and its own detection range for empty (docs/planner.md "Corridor")
        cfg = cfg.replace(detection_range=s.ego.sensor_range)
    if s.planner.planner_class not in (None, "qp"):
        from ego.planner_protocol import PlannerSetup

        from .planner_class import build_planner
        setup = PlannerSetup(s.road.geometry(), params, s.ego.set_speed, s.simulation.step,
                             cfg.scope.replan_period, s.ego.sensor_range)
        return build_planner(s.planner.planner_class, s.planner.options, setup), cfg  # type: ignore[return-value]
    from ego.planner.planner import OvertakePlanner

    return OvertakePlanner(cfg, s.road.geometry(), params.length, params.width, s.ego.set_speed), cfg


def make_agent(s: Scenario, kind: str, params: VehicleParams, plans: PlanRecord,
               keep_plan_trajectories: bool) -> EgoAgent:
    """The ego agent of driver `kind` (`ego.driver`): "planner", our driving stack on our
    bicycle model, recording its planner calls in `plans`; else SUMO's own models."""
    dt = s.simulation.step
    road = s.road.geometry()
    y0 = road.ego_lane_y if s.ego.lane == "ego" else road.left_lane_y
    start = EgoState(x=s.ego.x, y=y0, psi=0.0, vx=s.ego.speed, vy=0.0, yaw_rate=0.0)
    if kind != "planner":
        return SumoAgent(params, start, s.ego.set_speed, dt, s.ego.sensor_range, vtype=EGO_TYPE)
    control = s.control.config()
    planner, replan = None, None
    if s.planner.enabled:
        planner, cfg = make_planner(s, params)
        replan = cfg.scope.replan_period
    driver = EgoDriver(params, road, control, s.ego.set_speed, dt, planner=planner,
                       replan_period=replan, keep_plan_trajectories=keep_plan_trajectories,
                       plan_sink=plans, lane=s.ego.lane)
    return PlannerAgent(driver, params, start, dt, s.ego.sensor_range)


class Run:
    """A prepared run; `execute()` runs it and returns (summary, recorder, plans): plans is the
    list of PlanResults if the PlanRecord keeps them (the default), else empty."""

    def __init__(self, s: Scenario, driver: str | None = None, traffic: TrafficLog | None = None,
                 on_step: Callable[[int], None] | None = None,
                 keep_plan_trajectories: bool = True, trace: TraceLog | None = None,
                 plans: PlanRecord | None = None, sumo_files: SumoOutputs | None = None,
                 sumo_log: SumoLog | None = None):
        self.s = s
        self.keep_plan_trajectories = keep_plan_trajectories
        self.traffic = traffic          # traffic.csv, written as the run goes (None: not kept)
        self.trace = trace              # trace.csv, likewise
        self.plans = plans if plans is not None else PlanRecord(keep=True)   # plans.csv too
        self.on_step = on_step
        self.sumo_files = sumo_files    # SUMO's own outputs (cosim/sumo_outputs.py), or None
        self.sumo_log = sumo_log        # sumo.log (None: SUMO's messages are not kept)
        self.net: Path | None = None    # the network file, once built
        self.driver_kind = driver or s.ego.driver
        self.params = vehicle_params(s.ego.vehicle, **s.ego.overrides())

    def execute(self) -> tuple[dict, RunRecorder, list[PlanResult]]:
        s, p = self.s, self.params
        wall0 = time.perf_counter()
        net = self.net = build_network(s.road.geometry())
        agent = make_agent(s, self.driver_kind, p, self.plans, self.keep_plan_trajectories)
        referee = Referee(s.road.lane_width, p.length, p.width, s.simulation.step)
        recorder = RunRecorder(referee, self.plans, self.trace, self.traffic)
        baseline = self.driver_kind != "planner"
        traffic = plan_traffic(s, p, baseline)
        log = self.sumo_log
        sumo_args = list(agent.sumo_args) + (self.sumo_files.args() if self.sumo_files else [])
        sim = SumoSim(str(net), s.road.layout, s.road.length, s.simulation.step, s.simulation.seed,
                      s.road.speed_limit, sumo_args, vtypes_xml=traffic.types.xml(),
                      error_log=str(log.tmp) if log is not None else None,
                      lane_ids=self.traffic is not None)
        reactions = None
        with sim:
            scripts, at_start = add_traffic(sim, s, traffic)
            agent.insert(sim)
            sim.step()   # insertion step: SUMO places every t = 0 vehicle; our t = 0 starts here
            dropped, refused = insertion_refusals(sim, s, traffic, p, at_start, log)
            if refused:
                end = RunEnd("error", refused)
            else:
                reactions = make_reactions(sim, s, traffic, p, baseline)
                loop = ClosedLoop(sim, agent, recorder, scripts, s.road.length, p.length,
                                  s.simulation.step, s.steps, s.simulation.stop_after_collision_s,
                                  on_step=self.on_step, reactions=reactions)
                end = loop.run()
            if self.sumo_files is not None:
                self.sumo_files.capture(sim)        # what the replay files need, before close
        wall = time.perf_counter() - wall0
        summary = recorder.summary(s.name, s.simulation.seed, self.driver_kind, end, dropped,
                                   wall, reactions.reactions if reactions is not None else 0)
        return summary, recorder, self.plans.kept


def run_scenario(scenario: Scenario, out_dir: Path | None = None, plot: bool = False,
                 driver: str | None = None, options: RunOptions | None = None) -> dict:
    """One closed-loop run; returns the summary (docs/formats.md "Summary keys").

    `options` say what is written beyond the run files (figures, animation, plans_detail.parquet,
    SUMO's files; default: the figures if `plot`). A failure inside the run (SUMO, solver,
    numerics) gives outcome "error" with its message, never an exception; invalid input raises
    InputError before SUMO starts. Run files that cannot be written (disk full, quota, read-only
    directory) raise OutputError, their temporary files removed: the disk failed, not the run.
    """
    out = Path(out_dir) if out_dir is not None else None
    opts = options if options is not None else RunOptions(plot=plot)
    traffic = TrafficLog(out / "traffic.csv") if out is not None else None
    trace = TraceLog(out / "trace.csv") if out is not None else None
    detail = None
    if out is not None and opts.keeps_plans:    # only figures draw plans: batch runs keep none
        from .plan_detail import PlanDetailLog
        detail = PlanDetailLog(out / PLANS_DETAIL)
    plans = PlanRecord(out / "plans.csv" if out is not None else None, detail=detail)
    sumo_files = None
    if out is not None and (opts.sumo_outputs or opts.sumo_args.options):
        sumo_files = SumoOutputs(out, opts.sumo_outputs, opts.sumo_args)
    log = SumoLog(out / "sumo.log") if out is not None else None
    run = Run(scenario, driver, traffic, keep_plan_trajectories=detail is not None, trace=trace,
              plans=plans, sumo_files=sumo_files, sumo_log=log)
    files = [f for f in (trace, traffic, plans, log, sumo_files) if f is not None]
    try:
        summary, recorder, _ = run.execute()
    except Exception as e:   # noqa: BLE001 - a run that fails is a result, not a crash
        for f in files:
            if f is not log:
                f.drop()
        if out is not None and isinstance(e, OSError) and _run_files_failed(e, out):
            _files_lost(out, [log], e)        # the disk failed, not the run
        summary = failed_summary(scenario.name, scenario.simulation.seed, run.driver_kind,
                                 f"{type(e).__name__}: {e}")
        if out is not None:
            try:
                if log is not None:
                    log.commit()
                outputs.write_json(out / "summary.json", summary)
            except OSError as err:
                _files_lost(out, [log], err)
        return summary
    if out is not None:
        try:
            recorder.commit()
            if log is not None:
                log.commit()
            if sumo_files is not None and run.net is not None:
                sumo_files.commit(run.net, scenario.road.layout, scenario.name,
                                  scenario.simulation.step, max(recorder.t_end, 0.0))
            outputs.write_json(out / "summary.json", summary)   # last: it marks a complete run
        except OSError as e:
            _files_lost(out, files, e)
        if opts.plot or opts.animate:
            from .plot_command import draw_run

            try:
                draw_run(out, scenario, figures=opts.plot, animate=opts.animate,
                         figure_format=opts.figure_format)
            except OSError as e:
                raise OutputError(f"{out}: cannot write the figures: {storage_problem(e)}; the "
                                  f"run's files are complete: `cosim plot {out}` draws them "
                                  f"once the directory can take them") from e
    return summary


# errno of an OSError that says the disk or the directory failed, not the run: no space, quota,
# file too large, read-only file system, input/output error
STORAGE_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS, errno.EIO})


def _run_files_failed(e: OSError, out: Path) -> bool:
    """Whether `e` is a storage failure of the run's own files: a STORAGE_ERRNOS error of a
    file in `out`, or of no named file (a buffered write's flush, pyarrow's writer)."""
    if e.errno not in STORAGE_ERRNOS:
        return False
    if e.filename is None:
        return True
    path = Path(os.fsdecode(e.filename)).resolve()
    return Path(out).resolve() in path.parents


def _files_lost(out: Path, files: list, e: OSError) -> NoReturn:
    """The run's files cannot be written: remove their temporary files and say so (cosim run
    exits with status 1, docs/formats.md "The cosim command")."""
    for f in files:
        if f is not None:
            f.drop()
    raise OutputError(f"{out}: cannot write the run's files: {storage_problem(e)}; the run is "
                      f"incomplete (no summary.json): run it again with --force once the "
                      f"directory can take it") from e
