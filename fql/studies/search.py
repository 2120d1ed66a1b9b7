"""The model-based stage of the search over the readings (notebook ``13_which_reading``,
docs/model.md §7.24): Optuna's tree-structured Parzen estimator over the searched choices
(:data:`fql.studies.space.SEARCHED`), told every result of the factorial stage first.

The study is deterministic: a seeded ``TPESampler`` (multivariate, so that the choices are
modelled jointly), one trial at a time (ask, evaluate, tell), in-memory storage (the costly
part, the trained agents, is in the model store; replaying the study with the same seed asks
the same points, and every agent is then loaded), and the objective itself deterministic. A
point already evaluated is not evaluated again: its value is told again. The stopping rule
(:func:`run_search`): a fixed number of trials, or earlier once ``patience`` trials in a row
have not raised the best value by ``min_delta``.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import optuna
import pandas as pd

from fql.model import checks
from fql.studies.space import SEARCHED, Choice

Objective = Callable[[dict[str, Any]], tuple[float, dict[str, Any]]]


def distribution(choice: Choice) -> optuna.distributions.BaseDistribution:
    """The Optuna distribution of a searched choice (continuous on its grid)."""
    if choice.kind == "continuous":
        return optuna.distributions.FloatDistribution(*choice.bounds, step=choice.step)
    return optuna.distributions.CategoricalDistribution(list(choice.levels))


def suggest(trial: optuna.trial.BaseTrial, space: Sequence[Choice] = SEARCHED) -> dict[str, Any]:
    """One point of ``space`` from ``trial`` (suggested in the order of ``space``)."""
    out: dict[str, Any] = {}
    for c in space:
        if c.kind == "continuous":
            out[c.name] = trial.suggest_float(c.name, *c.bounds, step=c.step)
        else:
            out[c.name] = trial.suggest_categorical(c.name, list(c.levels))
    return out


def make_study(seed: int, n_startup: int = 10) -> optuna.Study:
    """An in-memory study maximising the objective with a seeded multivariate TPE sampler."""
    seed = checks.nonnegative_int(seed, "seed", 2**32 - 1)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        sampler = optuna.samplers.TPESampler(seed=seed, multivariate=True,
                                             n_startup_trials=n_startup)
    return optuna.create_study(direction="maximize", sampler=sampler)


def _key(params: Mapping[str, Any], space: Sequence[Choice]) -> tuple:
    return tuple(params[c.name] for c in space)


def tell_prior(study: optuna.Study, points: Sequence[tuple[Mapping[str, Any], float]],
               space: Sequence[Choice] = SEARCHED) -> None:
    """Add evaluated points ``(params, value)`` (the factorial stage) as completed trials."""
    dists = {c.name: distribution(c) for c in space}
    study.add_trials([optuna.trial.create_trial(params={c.name: p[c.name] for c in space},
                                                distributions=dists, value=float(v))
                      for p, v in points])


def run_search(study: optuna.Study, objective: Objective, n_trials: int, patience: int,
               min_delta: float, enqueue: Sequence[Mapping[str, Any]] = (),
               known: Mapping[tuple, float] | None = None,
               space: Sequence[Choice] = SEARCHED) -> pd.DataFrame:
    """Ask, evaluate and tell up to ``n_trials`` points (the ``enqueue`` points first), stopping
    earlier once ``patience`` trials in a row have not raised the best value of this stage by
    ``min_delta``. ``objective(params) -> (value, attributes)``; a point seen before (here, or
    in ``known``: point key -> value) is told its value again without evaluating it. One row
    per trial: ``trial``, the parameters, ``value``, ``evaluated`` (False: a repeat), ``best``
    (the stage's best so far) and the objective's attributes."""
    n_trials = checks.positive_int(n_trials, "n_trials")
    patience = checks.positive_int(patience, "patience")
    min_delta = checks.number(min_delta, "min_delta", 0.0)
    seen: dict[tuple, float] = dict(known or {})
    for p in enqueue:
        study.enqueue_trial({c.name: p[c.name] for c in space})
    rows: list[dict[str, Any]] = []
    best, top, since = -float("inf"), -float("inf"), 0
    for i in range(n_trials):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            trial = study.ask()
            params = suggest(trial, space)
        key = _key(params, space)
        attrs: dict[str, Any] = {}
        evaluated = key not in seen
        if evaluated:
            value, attrs = objective(dict(params))
            seen[key] = float(value)
        value = seen[key]
        study.tell(trial, value)
        if value > best + min_delta:
            best, since = value, 0
        else:
            since += 1
        top = max(top, value)
        rows.append({"trial": i, **params, "value": value, "evaluated": evaluated,
                     "best": top, **attrs})
        if since >= patience:
            break
    return pd.DataFrame(rows)


def point_key(params: Mapping[str, Any], space: Sequence[Choice] = SEARCHED) -> tuple:
    """The key :func:`run_search` knows a point by."""
    return _key(params, space)


__all__ = ["Objective", "distribution", "make_study", "point_key", "run_search", "suggest",
           "tell_prior"]
