"""What the figures of a run draw, read back from its run files alone (docs/formats.md "Run
files"): scenario.yaml (the road, the vehicles' sizes), trace.csv, traffic.csv and, where the
run wrote it, plans_detail.parquet. No matplotlib here.

Every surrounding vehicle gets a *class* from its lane and its direction of travel (from its
recorded positions, docs/architecture.md "Frame"): the figures colour by it.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ego.vehicle import vehicle_params

from .errors import InputError
from .run_options import PLANS_DETAIL, SCENARIO_COPY
from .scenario import Scenario, load_scenario

DEFAULT_SIZE = (4.6, 1.8)           # m, a vehicle of a scenario without its size (docs/formats.md)
# class -> legend label, in legend order
CLASSES = {
    "ahead": "same direction, ego lane",
    "adjacent": "same direction, left lane",
    "oncoming": "oncoming, left lane",
    "oncoming_in_ego_lane": "oncoming, ego lane",
}


@dataclass
class RunData:
    name: str
    lane_width: float           # m
    layout: str
    step: float                 # s
    ego_size: tuple[float, float]           # m, length and width
    trace: pd.DataFrame                     # trace.csv
    traffic: pd.DataFrame                   # traffic.csv, with columns `cls`, `length`, `width`
    plans: list | None                      # PlannedPath of plans_detail.parquet; None: not written

    @property
    def t_end(self) -> float:
        return float(self.trace.t.iloc[-1]) if len(self.trace) else 0.0

    def plan_at(self, t: float):
        """The last accepted plan of time t or before (None: none yet)."""
        best = None
        for p in self.plans or ():
            if p.t <= t + 1e-9:
                best = p
        return best


def _read_csv(path: Path, dtype: dict) -> pd.DataFrame:
    if not path.is_file():
        raise InputError(f"{path}: missing: not the directory of a cosim run (cosim run --out DIR "
                         f"writes it)")
    try:
        return pd.read_csv(path, dtype=dtype)
    except Exception as e:   # noqa: BLE001 - a damaged run file is bad input
        raise InputError(f"{path}: cannot read it: {e}") from None


def vehicle_sizes(s: Scenario) -> dict[str, tuple[float, float]]:
    """(length, width) by vehicle id: `traffic[]` ids, and each flow's id (its vehicles are
    `<flow id>.<n>`)."""
    sizes = {v.id: (v.length, v.width) for v in s.traffic}
    sizes.update({f.id: (f.length, f.width) for f in s.flows})
    return sizes


def classify(traffic: pd.DataFrame, layout: str) -> pd.Series:
    """The class of every row: lane from y, direction from the vehicle's recorded x (a vehicle
    seen once: from its lane and the road's layout)."""
    dx = traffic.groupby("id", sort=False).x.agg(lambda x: x.iloc[-1] - x.iloc[0])
    one_way = layout == "one_way"
    fallback = traffic.groupby("id", sort=False).y.first().map(
        lambda y: 1.0 if (one_way or y <= 0.0) else -1.0)
    direction = np.where(dx.abs() > 1e-6, np.sign(dx), fallback)
    forward = pd.Series(direction > 0, index=dx.index).reindex(traffic.id).to_numpy()
    left = traffic.y.to_numpy() > 0.0
    cls = np.where(forward, np.where(left, "adjacent", "ahead"),
                   np.where(left, "oncoming", "oncoming_in_ego_lane"))
    return pd.Series(cls, index=traffic.index)


def load_run(d: Path, s: Scenario | None = None, scenario_file: Path | None = None) -> RunData:
    """The run of directory `d`; its scenario `s`, else read from `scenario_file` (default
    d/scenario.yaml). Raises InputError naming the file for a missing or damaged one."""
    d = Path(d)
    if not d.is_dir():
        raise InputError(f"{d}: not a directory")
    if s is None:
        f = Path(scenario_file) if scenario_file is not None else d / SCENARIO_COPY
        if not f.is_file():
            raise InputError(f"{f}: missing: cosim run writes the scenario there; give the "
                             f"scenario file with --scenario FILE")
        s = load_scenario(f)
    trace = _read_csv(d / "trace.csv", {"mode": str})
    traffic = _read_csv(d / "traffic.csv", {"id": str, "sumo_lane": str, "lane": str})
    sizes = vehicle_sizes(s)
    size = [sizes.get(i, sizes.get(i.rsplit(".", 1)[0], DEFAULT_SIZE)) for i in traffic.id]
    traffic["length"] = [a for a, _ in size]
    traffic["width"] = [b for _, b in size]
    traffic["cls"] = classify(traffic, s.road.layout) if len(traffic) else []
    plans = None
    if (d / PLANS_DETAIL).is_file():
        from .plan_detail import read_plans_detail
        try:
            plans = read_plans_detail(d / PLANS_DETAIL)
        except Exception as e:   # noqa: BLE001
            raise InputError(f"{d / PLANS_DETAIL}: cannot read it: {e}") from None
    p = vehicle_params(s.ego.vehicle, **s.ego.overrides())
    return RunData(s.name, s.road.lane_width, s.road.layout, s.simulation.step,
                   (p.length, p.width), trace, traffic, plans)
