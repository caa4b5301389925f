"""SUMO's own files of a run, in the run directory (`cosim run --sumo-outputs` and `--sumo-arg`;
docs/formats.md "SUMO files").

With --sumo-outputs SUMO's FCD device records every vehicle, the ego included, every step
(`fcd.xml`: front bumper, SUMO angle, speed, lane), and once the run is over the directory gets
what SUMO needs to replay it: a copy of the network (`net.net.xml`), the vehicle types and
routes the run added through libsumo (`routes.rou.xml`) and `run.sumocfg`, so that
`sumo-gui -c DIR/run.sumocfg` shows the run. The replay uses SUMO's fcd-replay device (the way
SUMO's maintainers point users to for replaying recorded trajectories): it builds a vehicle for
every id of fcd.xml and moves it along its recorded positions, angles and speeds. Two settings
make that work for our runs (docs/cosim.md "Replaying a run in SUMO"): the types are an
additional file, which SUMO reads before the device builds its vehicles (a route file is read
later, and the device would not find `ego_type`); and the replay matches positions to lanes
itself, with the sublane model on, instead of taking fcd.xml's lanes: an ego that pulls out into
the oncoming lane is on EB_0, then WB_0, then EB_0, a route SUMO refuses (the two edges are not
connected), and without the sublane model its lateral offset would be lost.

Every file SUMO writes goes to a temporary file beside its target and is renamed into place once
SUMO has closed, like every run file (cosim/outputs.py); a run that fails leaves none.
"""
from __future__ import annotations

import os
import shutil
import weakref
import xml.etree.ElementTree as ET
from pathlib import Path

from sumo_net import EGO_EDGE, LEFT_EDGE

from .outputs import atomic_write, atomic_write_text, temp_beside
from .sumo_args import SumoArgs

NET, ROUTES, FCD, CONFIG = "net.net.xml", "routes.rou.xml", "fcd.xml", "run.sumocfg"
SUMO_FILES = (NET, ROUTES, FCD, CONFIG)
REPLAY_LATERAL_RESOLUTION = 0.5     # m, sublane width of the replay (any > 0 keeps the offsets)
EGO_COLOUR = "red"                  # the ego in sumo-gui; the traffic keeps SUMO's yellow


def _drop(paths: list[Path]) -> None:
    for p in paths:
        p.unlink(missing_ok=True)


class SumoOutputs:
    """The SUMO outputs of one run in directory `out`: `replay` (--sumo-outputs) and the
    pass-through options' outputs (--sumo-arg)."""

    def __init__(self, out: Path, replay: bool, passthrough: SumoArgs | None = None):
        self.out = Path(out)
        self.replay = replay
        self.passthrough = passthrough if passthrough is not None else SumoArgs()
        names = ([FCD] if replay else []) + list(self.passthrough.files)
        self._tmp = {n: temp_beside(self.out / n) for n in names}
        self._drop = weakref.finalize(self, _drop, list(self._tmp.values()))
        self._types: dict[str, dict[str, object]] = {}

    def args(self) -> list[str]:
        """SUMO's command-line options for these outputs."""
        paths = {n: str(p) for n, p in self._tmp.items()}
        fcd = ["--fcd-output", paths[FCD]] if self.replay else []
        return fcd + self.passthrough.command_line(paths)

    def capture(self, sim) -> None:
        """Before SUMO closes: what the replay files need from the running simulation."""
        if self.replay:
            self._types = sim.vehicle_types()

    def drop(self) -> None:
        """The run failed: remove SUMO's temporary files."""
        self._drop()

    def commit(self, net: Path, layout: str, name: str, step: float, t_end: float) -> None:
        """After SUMO closed: rename SUMO's files into place and write the replay files."""
        self._drop.detach()
        for n, tmp in self._tmp.items():
            with open(tmp, "rb+") as f:
                os.fsync(f.fileno())
            os.replace(tmp, self.out / n)
        if not self.replay:
            return
        atomic_write(self.out / NET, lambda p: shutil.copyfile(net, p))
        atomic_write_text(self.out / ROUTES, routes_xml(self._types, layout, name))
        atomic_write_text(self.out / CONFIG, sumocfg_xml(name, step, t_end))


def _text(root: ET.Element) -> str:
    ET.indent(root, "    ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _comment(text: str) -> ET.Element:
    """An XML comment (which may not hold "--", not even in a scenario's name)."""
    while "--" in text:
        text = text.replace("--", "- -")
    return ET.Comment(f" {text} ")  # type: ignore[return-value]  # a comment is an Element


def _attr(v: object) -> str:
    return repr(float(v)) if isinstance(v, float) else str(v)


def routes_xml(types: dict[str, dict[str, object]], layout: str, name: str) -> str:
    """The vehicle types and routes the run added to SUMO (docs/cosim.md "Vehicle types" and
    "Networks"), as a SUMO routes document; the ego's type is drawn red."""
    root = ET.Element("routes")
    root.append(_comment(f"vehicle types and routes of run {name!r}, as the run added them to "
                         f"SUMO through libsumo (written by cosim run with its SUMO outputs)"))
    for tid, attrs in types.items():
        el = ET.SubElement(root, "vType", {"id": tid, **{k: _attr(v) for k, v in attrs.items()}})
        if tid == "ego_type":
            el.set("color", EGO_COLOUR)
    ET.SubElement(root, "route", id="r_ego_lane", edges=EGO_EDGE[layout])
    ET.SubElement(root, "route", id="r_left_lane", edges=LEFT_EDGE[layout])
    return _text(root)


def _section(root: ET.Element, tag: str, options: dict[str, str]) -> None:
    sec = ET.SubElement(root, tag)
    for k, v in options.items():
        ET.SubElement(sec, k, value=v)


def sumocfg_xml(name: str, step: float, t_end: float) -> str:
    """A SUMO configuration that replays fcd.xml (module docstring): `sumo-gui -c run.sumocfg`.
    Paths are relative to the configuration's own directory, as SUMO reads them."""
    root = ET.Element("configuration")
    root.append(_comment(f"replays run {name!r}: sumo-gui -c run.sumocfg. SUMO's fcd-replay "
                         f"device moves every vehicle of fcd.xml along its recorded positions, "
                         f"angles and speeds (written by cosim run with its SUMO outputs)"))
    _section(root, "input", {"net-file": NET, "additional-files": ROUTES})
    # SUMO labels each FCD step with the time it began: the run's t (docs/cosim.md "Replaying
    # a run in SUMO"); one step more shows the last one
    _section(root, "time", {"begin": "0", "end": repr(round(t_end + step, 6)),
                           "step-length": repr(step)})
    _section(root, "processing", {"lateral-resolution": repr(REPLAY_LATERAL_RESOLUTION),
                                 "collision.action": "none", "time-to-teleport": "-1"})
    # the device starts each vehicle at SUMO's default departure speed and then sets the
    # recorded one, which SUMO reports as emergency braking in the first step
    _section(root, "report", {"no-warnings": "true", "no-step-log": "true"})
    _section(root, "fcd_replay", {"device.fcd-replay.files": FCD,
                                 "device.fcd-replay.consistency": "x,y,speed,angle,type"})
    _section(root, "gui_only", {"delay": repr(round(step * 1000.0, 3))})   # ms a step: real time
    return _text(root)
