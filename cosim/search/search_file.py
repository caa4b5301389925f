"""The search file (docs/formats.md "Search file"): a batch file whose runs an optimiser
chooses, plus what to minimise or maximise. `load_search` checks everything before any run starts and
raises one `InputError` listing every problem, each ``FILE: FIELD: what is wrong``.

The batch part (scenario, runs as the budget, seed, vary, group_by, name, description) is
checked by cosim/batch/batch_file.py `load_batch`, as for a batch; the search keys here.
"""
from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, StrictFloat, StrictInt, StrictStr, ValidationError

from ..batch.batch_file import Batch, load_batch, looks_like_batch
from ..errors import InputError
from ..keys import FAILED_RUN_KEYS, RUN_KEYS, SAFETY_KEYS, SUMMARY_KEYS
from ..scenario import _pydantic_problems, read_yaml

SEARCH_KEYS = ("objective", "sampler", "startup_trials", "worst")
SAMPLERS = ("tpe", "cmaes", "random")
SENSES = ("minimise", "maximise")      # objective.minimise or objective.maximise
# summary keys that are not numbers: nothing to minimise
NOT_NUMERIC = frozenset({"scenario", "outcome", "driver", "end_reason", "error",
                         "no_overtake_reason", "unfinished_overtake", "seed",
                         "collision_with", "collision_kind"})
OBJECTIVE_KEYS = tuple(k for k in dict.fromkeys(SUMMARY_KEYS + SAFETY_KEYS + RUN_KEYS + FAILED_RUN_KEYS)
                       if k not in NOT_NUMERIC)
DEFAULT_STARTUP = {"tpe": 10, "cmaes": 0, "random": 0}   # random trials before the model
DEFAULT_WORST = 5
MAX_WORST = 100


class _ObjectiveModel(BaseModel):
    model_config = ConfigDict(extra="forbid")

    minimise: StrictStr | None = None
    maximise: StrictStr | None = None
    missing: StrictFloat | StrictInt | None = None


class _SearchModel(BaseModel):
    model_config = ConfigDict(extra="forbid")

    objective: _ObjectiveModel
    sampler: Literal["tpe", "cmaes", "random"] = "tpe"
    startup_trials: StrictInt | None = Field(None, ge=0)
    worst: StrictInt = Field(DEFAULT_WORST, ge=1, le=MAX_WORST)


@dataclass
class Search:
    """A validated search file: its batch part and its search settings."""

    path: Path
    raw: dict                   # the whole file, as written
    batch: Batch                # the batch part (runs = the budget)
    objective: str              # the summary key to minimise or maximise
    sense: str                  # "minimise" or "maximise"
    missing: float | None       # told to the optimiser when a run has no value for it
    sampler: str
    startup_trials: int
    worst: int                  # how many worst/rank_NN.yaml files

    @property
    def sign(self) -> float:
        """+1 when minimising, -1 when maximising: the optimiser minimises sign * value."""
        return 1.0 if self.sense == "minimise" else -1.0

    @property
    def runs(self) -> int:
        return self.batch.runs

    @property
    def seed(self) -> int:
        return self.batch.seed

    def fingerprint(self) -> str:
        """A hash of everything that decides the trials (the batch's, the objective, the
        sampler and its start); `--resume` refuses a directory made with another."""
        blob = json.dumps({"batch": self.batch.fingerprint(), "objective": self.objective,
                           **({"sense": self.sense} if self.sense != "minimise" else {}),
                           "missing": self.missing, "sampler": self.sampler,
                           "startup": self.startup_trials}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


def looks_like_search(data: Any) -> bool:
    """True for the YAML of a search file: a batch file with an `objective`."""
    return looks_like_batch(data) and "objective" in data


def _search_problems(raw: dict, src: str) -> tuple[_SearchModel | None, list[str]]:
    """(the search settings, the problems of the search keys and of keys a search forbids)."""
    problems: list[str] = []
    if "objective" not in raw:
        problems.append(f"{src}: objective: required: {{minimise: KEY}} (or {{maximise: KEY}}), a summary "
                        f"key such as min_ttc_s")
    if "sampling" in raw:
        problems.append(f"{src}: sampling: a search chooses its runs with `sampler` "
                        f"({', '.join(SAMPLERS)}); remove sampling")
    if "paired" in raw:
        problems.append(f"{src}: paired: a search's runs are not a grid, every run has its own seed; "
                        f"remove paired")
    if "pair_by" in raw:
        problems.append(f"{src}: pair_by: a search chooses each run's values itself, it has no sampled "
                        f"points to pair; remove pair_by")
    if "variants" in raw:
        problems.append(f"{src}: variants: a search drives one configuration towards its worst "
                        f"cases; search each variant with a file of its own (its values set in "
                        f"the base scenario), or compare them with a batch")
    if "runs" not in raw:
        problems.append(f"{src}: runs: required: the search's budget, how many runs it may make")
    if problems:
        return None, problems
    try:
        m = _SearchModel.model_validate({k: raw[k] for k in SEARCH_KEYS if k in raw})
    except ValidationError as e:
        return None, _pydantic_problems(src, e, _SearchModel)
    given = [s for s in SENSES if getattr(m.objective, s) is not None]
    if len(given) != 1:
        problems.append(f"{src}: objective: give exactly one of minimise or maximise (got "
                        f"{' and '.join(given) or 'neither'}), a summary key such as min_ttc_s")
    for sense in given:
        key = getattr(m.objective, sense)
        if key not in OBJECTIVE_KEYS:
            hint = "not a number" if key in NOT_NUMERIC else "not a summary key"
            problems.append(f"{src}: objective.{sense}: {key!r} is {hint} (one of {', '.join(OBJECTIVE_KEYS)})")
    if m.objective.missing is not None and not math.isfinite(m.objective.missing):
        problems.append(f"{src}: objective.missing: must be a finite number (got {m.objective.missing!r})")
    return m, problems


def load_search(path: str | Path) -> Search:
    """Read and check a search file; InputError listing every problem."""
    path = Path(path)
    src = str(path)
    raw = read_yaml(path)
    if not isinstance(raw, dict):
        raise InputError(f"{src}: (file): must be a mapping of search settings (got {type(raw).__name__})")
    m, problems = _search_problems(raw, src)
    batch = None
    if "runs" in raw and "sampling" not in raw:
        try:
            batch = load_batch(path, data={k: v for k, v in raw.items() if k not in SEARCH_KEYS})
        except InputError as e:
            problems += e.problems
    if batch is not None and not batch.vary:
        problems.append(f"{src}: vary: a search needs at least one varied path")
    if problems or m is None or batch is None:
        raise InputError(problems)
    startup = m.startup_trials if m.startup_trials is not None else DEFAULT_STARTUP[m.sampler]
    sense = next(s for s in SENSES if getattr(m.objective, s) is not None)
    return Search(path=path, raw=raw, batch=batch, objective=getattr(m.objective, sense), sense=sense,
                  missing=None if m.objective.missing is None else float(m.objective.missing),
                  sampler=m.sampler, startup_trials=min(startup, batch.runs), worst=m.worst)
