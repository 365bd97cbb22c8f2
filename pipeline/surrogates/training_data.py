"""What a metamodel is fitted to: the usable designs of the responses table, the seeded split and folds, and
one response's arrays (designs, values, regime labels, per-condition values of a composed response)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..errors import StageError
from .base import ConditionData

MIN_ROWS = 10  # fewest usable designs the stage fits on (with at least 2 per CV fold)
MIN_TEST_ROWS = 2  # fewest held-out designs (R^2 needs two)


def fitted_responses(section, problem):
    """The responses ``fit.responses`` names, every response of the problem by default."""
    return tuple(section.responses) if section.responses is not None else tuple(r.name for r in problem.responses)


def _regime_names(problem):
    """(per-condition label prefix, design-level label column) of the problem's regimes, None where it has none."""
    return getattr(problem, "regime_prefix", None), getattr(problem, "regime_column", None)


def _suffixes(problem):
    """The conditions' labels as the per-condition columns end (``T20_f1`` of ``rms_T20_f1``)."""
    return [label.split("_", 1)[1] if "_" in label else label for label in problem.condition_labels()]


def usable_designs(responses: pd.DataFrame, names, log_responses: bool, design_names=()) -> pd.DataFrame:
    """The rows to fit on: status "ok" and every response in ``names`` finite (and > 0 with logs);
    ``design_names``: the design variables the table must hold."""
    missing = [c for c in ["sample_id", "status", *design_names, *names] if c not in responses.columns]
    if missing:
        raise StageError(f"fit: the responses table lacks columns {missing}; rerun the simulate stage")
    ok = responses["status"].astype(str).eq("ok").to_numpy().copy()
    values = responses[list(names)].to_numpy(float)
    ok &= np.all(np.isfinite(values), axis=1)
    if log_responses:
        bad = [n for j, n in enumerate(names) if np.any(values[ok, j] <= 0)]
        if bad:
            raise StageError(f"fit.log_responses=true needs positive responses; {bad} have values <= 0: "
                             "set fit.log_responses=false")
    return responses.loc[ok].sort_values("sample_id", kind="stable").reset_index(drop=True)


def split_designs(n, section):
    """Seeded train/test index split and the CV folds of the training split."""
    from sklearn.model_selection import KFold, train_test_split

    train, test = train_test_split(np.arange(n), test_size=section.test_fraction, random_state=section.seed)
    train, test = np.sort(train), np.sort(test)
    if len(test) < MIN_TEST_ROWS or len(train) < 2 * section.cv_folds:
        raise StageError(f"fit: {n} usable designs give {len(train)} training and {len(test)} test designs; "
                         f"need >= {2 * section.cv_folds} training (2 per fold, fit.cv_folds={section.cv_folds}) "
                         f"and >= {MIN_TEST_ROWS} test designs: change fit.test_fraction={section.test_fraction} "
                         "or sample more designs")
    folds = list(KFold(n_splits=section.cv_folds, shuffle=True, random_state=section.seed).split(train))
    return train, test, [(train[a], train[b]) for a, b in folds]


def condition_data(data: pd.DataFrame, response: str, problem):
    """The per-condition values ``response`` is composed of, or (None, why not).

    Returns
    -------
    (ConditionData or None, str)
        The values, the per-condition stop labels (``stop_<condition>``
        columns, else the design's ``stop_contact`` for every condition, else
        None) and a note saying which labels were used, or the reason there
        are none.
    """
    comp = problem.composition(response)
    if comp is None:
        return None, f"{response} is not composed of per-condition values"
    quantity = comp.prefix.rstrip("_")
    suffixes = _suffixes(problem)
    columns = [comp.prefix + s for s in suffixes]
    missing = [c for c in columns if c not in data.columns]
    if missing:
        return None, f"the responses table has no per-condition {quantity} columns ({', '.join(missing[:3])} ...)"
    values = data[columns].to_numpy(float)
    if not np.all(np.isfinite(values)):
        return None, f"non-finite per-condition {quantity} values of usable designs"
    prefix, column = _regime_names(problem)
    word = getattr(problem, "regime_word", "regime")  # what the labels are called in notes (the ISU's: stop)
    stops = [f"{prefix}{s}" for s in suffixes]
    if prefix and all(c in data.columns for c in stops):
        regimes, note = data[stops].to_numpy(bool), f"per-condition {word} labels"
    elif column and column in data.columns:
        regimes, note = np.repeat(data[[column]].to_numpy(bool), len(columns), axis=1), \
            f"{column} for every condition (no per-condition {word} labels)"
    else:
        regimes, note = None, "no regime labels"
    return ConditionData(values, regimes, tuple(suffixes)), note


@dataclass
class ResponseData:
    """One response's training data: designs, values, design-level regime, per-condition values."""

    X: np.ndarray
    y: np.ndarray
    regime: np.ndarray | None
    conditions: ConditionData | None
    note: str

    def rows(self, idx):
        return dict(regime=None if self.regime is None else self.regime[idx],
                    conditions=None if self.conditions is None else self.conditions.rows(idx))


def response_data(data: pd.DataFrame, response: str, problem) -> ResponseData:
    """The arrays a metamodel of ``response`` is fitted to, from the usable designs."""
    conditions, note = condition_data(data, response, problem)
    column = _regime_names(problem)[1]
    regime = data[column].to_numpy(bool) if column and column in data.columns else None
    return ResponseData(problem.space.array(data), data[response].to_numpy(float), regime, conditions, note)
