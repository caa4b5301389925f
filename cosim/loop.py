"""The closed loop of one run, step by step (docs/architecture.md "One step", docs/cosim.md
"Pushing the ego"). Data flows one way in every step:

1. read: SUMO state -> the ego and the traffic snapshot (SumoSim.read);
2. drive: the ego agent's state and inputs (ego_agent.EgoAgent: our driving stack, or SUMO's
   own models for the baseline);
3. record: the referee, the run files, the peaks (recorder.RunRecorder);
4. stop: a decided run, the road's end or the duration;
5. move: the bicycle model integrates the inputs and the new pose is pushed into SUMO (or, for
   the baseline, SUMO moves the ego in its step);
6. script the scenario's speed changes and the traffic's reactions to the ego
   (cosim/reaction.py), then SUMO steps.
"""
from __future__ import annotations

from collections.abc import Callable

from .ego_agent import EgoAgent
from .reaction import EgoReactions
from .recorder import RunEnd, RunRecorder
from .sumo_sim import SumoSim
from .traffic import SpeedScript

# vehicle id -> (its script, the SumoSim setter that sends its speed: False once it is gone)
Scripts = dict[str, tuple[SpeedScript, Callable[[str, float], bool]]]


class ClosedLoop:
    def __init__(self, sim: SumoSim, agent: EgoAgent, recorder: RunRecorder, scripts: Scripts,
                 road_length: float, ego_length: float, dt: float, steps: int,
                 stop_after_collision: float, on_step: Callable[[int], None] | None = None,
                 reactions: EgoReactions | None = None):
        self.sim = sim
        self.agent = agent
        self.recorder = recorder
        self.scripts = scripts
        self.road_end = road_length - 1.0       # m, the ego's front may not pass this
        self.half_length = 0.5 * ego_length
        self.dt = dt
        self.steps = steps
        self.stop_after = stop_after_collision
        self.on_step = on_step        # called with the step index after each step (benchmarks)
        self.reactions = reactions    # SUMO drivers that react to the ego (None: none do)

    def run(self) -> RunEnd:
        # each stage's bound method looked up once for the run, not once per step
        read, drive, record, moved_on = self.sim.read, self.agent.drive, self.recorder.step, \
            self.recorder.moved
        end_of, move, script, step_sumo = self._end, self.agent.move, self._script_speeds, \
            self.sim.step
        react = self.reactions.update if self.reactions is not None else None
        on_step, dt = self.on_step, self.dt
        k = 0
        while True:
            t = k * dt
            seen = read(t)                                    # 1. read
            if seen is None:
                return self._ego_gone()
            ego = drive(t, seen)                              # 2. drive
            record(t, seen, ego)                              # 3. record
            end = end_of(k, t, ego.state.x)                   # 4. stop
            if end is not None:
                return end
            moved = move(t)                                   # 5. move
            if moved.error:
                return RunEnd("error", moved.error)
            moved_on(moved)
            if self.scripts:
                script(t + dt)                                # 6. script, react, step SUMO
            if react is not None:
                react(t, seen.traffic, ego.state)
            step_sumo()
            if on_step is not None:
                on_step(k)
            k += 1

    def _ego_gone(self) -> RunEnd:
        """SUMO no longer has the ego (docs/cosim.md "Pitfalls")."""
        if self.recorder.referee.off_road:    # it drove off the road first: that is the outcome
            return RunEnd("off_road")
        return RunEnd("error", "the ego left the SUMO network")

    def _end(self, k: int, t: float, x: float) -> RunEnd | None:
        """Why the run stops after step k at time t, with the ego's centre at x; None: it goes on."""
        ref = self.recorder.referee
        if ref.terminal_time is not None and t - ref.terminal_time >= self.stop_after - 1e-9:
            return RunEnd("collision" if ref.first_collision_t is not None else "off_road")
        if x + self.half_length >= self.road_end:
            return RunEnd("road_end")
        if k == self.steps:
            return RunEnd("duration")
        return None

    def _script_speeds(self, t_next: float) -> None:
        """Send the scripted speeds of the end of this step (docs/cosim.md "Scripted speed
        changes")."""
        for vid, (script, setter) in self.scripts.items():
            v = script.update(t_next, self.dt)
            if v is not None and not setter(vid, v):
                script.stop()               # the vehicle has left the simulation
