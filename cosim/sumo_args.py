"""`cosim run --sumo-arg NAME=VALUE`: SUMO options passed through to the run's SUMO, from a known
list (docs/formats.md "The cosim command").

Only options that add outputs or output detail, or switch on SUMO's safety surrogate measures
(the SSM device), are allowed: the options cosim sets itself (step, seed, collisions,
teleports, insertion; docs/cosim.md "Starting SUMO") decide what a run means, and an option
that changed SUMO's models would make the run files disagree with the documentation. An output
option's value is a plain file name: SUMO writes it into the run directory, to a temporary file
renamed into place once SUMO has closed, and it goes into the directory's manifest like every
file cosim writes.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

from .errors import InputError

# option -> kind of value: file (a file name in the run directory), bool, float, int, words
ALLOWED: dict[str, str] = {
    "tripinfo-output": "file",
    "tripinfo-output.write-unfinished": "bool",
    "summary-output": "file",
    "vehroute-output": "file",
    "vehroute-output.write-unfinished": "bool",
    "vehroute-output.exit-times": "bool",
    "lanechange-output": "file",
    "collision-output": "file",
    "statistic-output": "file",
    "emission-output": "file",
    "device.ssm.probability": "float",
    "device.ssm.file": "file",
    "device.ssm.measures": "words",
    "device.ssm.thresholds": "words",
    "device.ssm.range": "float",
    "device.ssm.extratime": "float",
    "device.ssm.trajectories": "bool",
    "fcd-output.acceleration": "bool",
    "fcd-output.distance": "bool",
    "fcd-output.max-leader-distance": "float",
    "precision": "int",
}
# the SSM device writes one file per vehicle into the working directory unless told a file
SSM_DEFAULT_FILE = "ssm.xml"
_FILE = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,99}")
_WORDS = re.compile(r"[A-Za-z0-9_.,+ -]{1,200}")


@dataclass(frozen=True)
class SumoArgs:
    """Validated pass-through options: (name, value) in the order given; `files` are the names
    of the output files among them, in the run directory."""

    options: tuple[tuple[str, str], ...] = ()
    files: tuple[str, ...] = ()

    def command_line(self, paths: dict[str, str]) -> list[str]:
        """SUMO's arguments; `paths` maps each output file name to the path SUMO writes."""
        out: list[str] = []
        for name, value in self.options:
            out += [f"--{name}", paths[value] if ALLOWED[name] == "file" else value]
        return out


def _value(name: str, kind: str, value: str) -> str:
    """The value SUMO gets; raises ValueError with what is wrong."""
    if kind == "file":
        if not _FILE.fullmatch(value):
            raise ValueError("must be a plain file name (letters, digits, '_', '.', '-'; "
                             "no directory, not starting with '.' or '-'): SUMO writes it into "
                             "the run directory")
        return value
    if kind == "bool":
        if value.lower() not in ("true", "false"):
            raise ValueError("must be true or false")
        return value.lower()
    if kind == "int":
        if not re.fullmatch(r"[0-9]{1,2}", value):
            raise ValueError("must be a whole number from 0 to 99")
        return value
    if kind == "float":
        try:
            x = float(value)
        except ValueError:
            raise ValueError("must be a number") from None
        if not math.isfinite(x) or x < 0:
            raise ValueError("must be a finite number >= 0")
        return repr(x)
    if not _WORDS.fullmatch(value):
        raise ValueError("must be words of letters, digits and '_.,+-', separated by spaces")
    return value


def parse_sumo_args(items: list[str] | None, reserved: tuple[str, ...] = ()) -> SumoArgs:
    """Check every `--sumo-arg NAME=VALUE`; raise InputError with one line per problem.
    `reserved` are file names cosim writes itself (an output may not take one)."""
    problems: list[str] = []
    options: list[tuple[str, str]] = []
    seen: set[str] = set()
    for item in items or []:
        name, sep, value = item.partition("=")
        name = name.strip().lstrip("-")
        where = f"--sumo-arg {item}"
        if not sep or not name:
            problems.append(f"{where}: must be NAME=VALUE, e.g. tripinfo-output=tripinfo.xml")
            continue
        kind = ALLOWED.get(name)
        if kind is None:
            problems.append(f"{where}: {name!r} is not an option cosim passes to SUMO (allowed: "
                            f"{', '.join(sorted(ALLOWED))})")
            continue
        if name in seen:
            problems.append(f"{where}: {name} given twice")
            continue
        seen.add(name)
        try:
            v = _value(name, kind, value.strip())
        except ValueError as e:
            problems.append(f"{where}: {e} (got {value!r})")
            continue
        if kind == "file" and v in reserved:
            problems.append(f"{where}: {v!r} is a file cosim writes itself")
        elif kind == "file" and v in {x for n, x in options if ALLOWED[n] == "file"}:
            problems.append(f"{where}: output file {v!r} named twice")
        else:
            options.append((name, v))
    if any(n.startswith("device.ssm.") for n, _ in options) and "device.ssm.file" not in seen:
        if SSM_DEFAULT_FILE in {v for n, v in options if ALLOWED[n] == "file"}:
            problems.append(f"--sumo-arg: the SSM device writes {SSM_DEFAULT_FILE}, already the "
                            f"file of another option: name its file with device.ssm.file=NAME")
        options.append(("device.ssm.file", SSM_DEFAULT_FILE))
    files = [v for n, v in options if ALLOWED[n] == "file"]
    if problems:
        raise InputError(problems)
    return SumoArgs(tuple(options), tuple(files))
