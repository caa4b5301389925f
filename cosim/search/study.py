"""The Optuna side of a search (docs/formats.md "Search file", "Search results"): the study in
DIR/optuna.journal (Optuna's JournalStorage, an append-only log of every ask and tell, which
`--resume` reloads), one sampler per trial, and the trials asked in the unit cube
(cosim/search/unit_space.py). Optuna is imported here only, and only when a search runs.

Determinism (docs/cosim.md "Determinism"): each trial's sampler is made afresh with a seed of
the search seed and the trial number, so a trial depends only on the study's history in the
journal, not on how many trials this process asked before: a resumed search asks the same
trials as one that was never interrupted. The history a trial sees is fixed by the generation
size (cosim/search/runner.py); with TPE the trials asked together see each other through the
constant liar.
"""
from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from .search_file import Search

JOURNAL = "optuna.journal"
STUDY = "cosim-search"
_KEY_SAMPLER = 3            # spawn key of the samplers' seeds (sampling.py uses 0-2)


def optuna() -> Any:
    """The optuna module, quiet (warnings and info logs off: the search prints its own)."""
    import optuna as _optuna
    _optuna.logging.set_verbosity(_optuna.logging.WARNING)
    warnings.filterwarnings("ignore", category=_optuna.exceptions.ExperimentalWarning)
    return _optuna


def sampler_seed(search_seed: int, trial: int) -> int:
    ss = np.random.SeedSequence(int(search_seed), spawn_key=(_KEY_SAMPLER, int(trial)))
    return int(ss.generate_state(1, np.uint32)[0] & 0x7FFFFFFF)


def make_sampler(search: Search, trial: int) -> Any:
    """The sampler that asks trial `trial`."""
    o = optuna()
    seed = sampler_seed(search.seed, trial)
    if search.sampler == "random":
        return o.samplers.RandomSampler(seed=seed)
    if search.sampler == "cmaes":
        return o.samplers.CmaEsSampler(seed=seed, n_startup_trials=search.startup_trials,
                                       independent_sampler=o.samplers.RandomSampler(seed=seed),
                                       warn_independent_sampling=False)   # trials before any history
    return o.samplers.TPESampler(seed=seed, n_startup_trials=search.startup_trials,
                                 multivariate=True, constant_liar=True)


def distributions(search: Search) -> dict[str, Any]:
    """Every varied path as a unit number."""
    o = optuna()
    return {p: o.distributions.FloatDistribution(0.0, 1.0) for p in search.batch.vary}


def open_study(out: Path, resume: bool) -> Any:
    """The study of DIR/optuna.journal: a new one, or (`resume`) the one there."""
    o = optuna()
    path = Path(out) / JOURNAL
    if not resume:
        path.unlink(missing_ok=True)
    storage = o.storages.JournalStorage(o.storages.journal.JournalFileBackend(str(path)))
    return o.create_study(study_name=STUDY, storage=storage, direction="minimize",
                          load_if_exists=True)


def trial_units(search: Search, study: Any, number: int) -> list[float]:
    """The unit point of trial `number`, asked now if the study does not hold it yet (trials are
    asked in order: `number` is then the next one)."""
    trials = study.get_trials(deepcopy=False)
    if number < len(trials):
        params = trials[number].params
        missing = [p for p in search.batch.vary if p not in params]
        if missing:
            raise InputError(f"{JOURNAL}: trial {number} has no value for "
                             f"{', '.join(missing)} (the search was killed while asking it); "
                             f"start again with --force")
        return [float(params[p]) for p in search.batch.vary]
    if number != len(trials):
        raise RuntimeError(f"trial {number} asked out of order ({len(trials)} in the study)")
    study.sampler = make_sampler(search, number)
    trial = study.ask(fixed_distributions=distributions(search))
    return [float(trial.params[p]) for p in search.batch.vary]


def tell(study: Any, number: int, value: float | None) -> None:
    """Tell trial `number` its value (None: failed), unless the study already knows it."""
    o = optuna()
    t = study.get_trials(deepcopy=False)[number]
    if t.state.is_finished():
        return
    if value is None:
        study.tell(number, state=o.trial.TrialState.FAIL)
    else:
        study.tell(number, float(value))


def importances(study: Any, params: list[str]) -> dict[str, float]:
    """{path: importance} for reaching the lowest values told, i.e. the worst runs (Optuna's
    PED-ANOVA), most important first; {} when there are too few complete trials to say."""
    o = optuna()
    try:
        imp = o.importance.get_param_importances(
            study, evaluator=o.importance.PedAnovaImportanceEvaluator(), params=params)
    except Exception:   # noqa: BLE001 - e.g. fewer complete trials than the evaluator needs
        return {}
    return {k: float(v) for k, v in imp.items()}
