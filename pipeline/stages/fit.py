"""Stage 3: metamodels of the responses, chosen by validation (paper Section 4.3).

For each response (``fit.responses``, by default every entry of
:data:`pipeline.model.study.RESPONSES`: f1, f2, max_rms) every candidate of
``fit.candidates`` (:mod:`pipeline.surrogates`) is judged on data it did not
see, two ways:

- ``test``: fitted on the training split, scored on a seeded held-out split of
  ``test_fraction`` of the usable designs;
- ``cv``: ``cv_folds``-fold cross-validation inside the training split (shuffled,
  seeded), scored on the pooled out-of-fold predictions (so ``n_eval`` is the
  size of the training split); ``fit_time_s`` of a cv row is the mean per fold.

Scores are R^2 and RMSE (scikit-learn) in the response's own units, also when
``log_responses`` fits log(y). The candidate with the best test score
(``criterion``: highest R^2 or lowest RMSE) is selected and refit on all usable
designs; that refit is the stage's model of the response. The same split and
folds serve every response and candidate.

Usable designs are those with status "ok" and finite values of every response
fitted; failed designs are left out (the simulate stage caps their share).
The ``stop_contact`` column of the responses (the design rides a travel stop in
some condition) is passed to the candidates as the regime label; only
``kriging_regimes`` uses it.
"""
from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..jsonable import jsonable
from ..model.parameters import DESIGN_VARIABLES
from ..surrogates import SurrogateFitError, make_surrogate
from . import StageError

MIN_ROWS = 10  # fewest usable designs the stage fits on (with at least 2 per CV fold)
MIN_TEST_ROWS = 2  # fewest held-out designs (R^2 needs two)

VALIDATION_COLUMNS = ["response", "model", "split", "r2", "rmse", "fit_time_s", "n_train", "n_eval", "selected",
                      "info"]
PREDICTION_COLUMNS = ["response", "model", "sample_id", "split", "actual", "predicted"]


class Metamodels(dict):
    """Response -> selected fitted metamodel, as the ``metamodels`` artifact holds it.

    Attributes
    ----------
    selection : dict
        Response -> {"model", "r2_test", "rmse_test", "r2_cv", "rmse_cv"}
        (``metamodels/selection.json``).
    """

    def __init__(self, models, selection):
        super().__init__(models)
        self.selection = selection


@dataclass
class FitOutput:
    """What the fit stage returns.

    Attributes
    ----------
    validation : DataFrame
        One row per response x candidate x split ("test", "cv"):
        :data:`VALIDATION_COLUMNS`; ``info`` is the fit's details as JSON (Kriging
        hyperparameters, conditioning and fallbacks, the RBF width chosen, errors).
    predictions : DataFrame
        :data:`PREDICTION_COLUMNS`: every candidate on the test split, and the
        selected candidate (fitted on the training split) on the training split.
    models : dict
        Response -> selected surrogate refit on all usable designs.
    selection : dict
        Response -> {"model", "r2_test", "rmse_test", "r2_cv", "rmse_cv"} (plain floats).
    """

    validation: pd.DataFrame
    predictions: pd.DataFrame
    models: dict
    selection: dict


def usable_designs(responses: pd.DataFrame, names, log_responses: bool) -> pd.DataFrame:
    """The rows to fit on: status "ok" and every response in ``names`` finite (and > 0 with logs)."""
    missing = [c for c in ["sample_id", "status", *DESIGN_VARIABLES, *names] if c not in responses.columns]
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


def _scores(actual, predicted):
    """(R^2, RMSE) or NaNs when a prediction is not finite."""
    from sklearn.metrics import mean_squared_error, r2_score

    if not np.all(np.isfinite(predicted)):
        return float("nan"), float("nan")
    return float(r2_score(actual, predicted)), float(np.sqrt(mean_squared_error(actual, predicted)))


def _json(obj):
    return json.dumps(jsonable(obj), sort_keys=True, default=str)


class _Candidate:
    """One candidate on one response: its test-split fit and its cross-validation."""

    def __init__(self, name, section, ctx):
        self.name, self.section, self.ctx = name, section, ctx

    def new(self):
        return make_surrogate(self.name, self.ctx.lower, self.ctx.upper, seed=self.section.seed,
                              log_response=self.section.log_responses)

    def evaluate(self, X, y, train, test, folds, regime=None):
        self.error = None
        self.model = None
        sub = (lambda idx: None) if regime is None else (lambda idx: regime[idx])
        try:
            self.model = self.new().fit(X[train], y[train], regime=sub(train))
            self.test_pred = self.model.predict(X[test])
            self.train_pred = self.model.predict(X[train])
            self.r2_test, self.rmse_test = _scores(y[test], self.test_pred)
            oof = np.empty(len(y))
            times, fallbacks = [], []
            for tr, te in folds:
                m = self.new().fit(X[tr], y[tr], regime=sub(tr))
                oof[te] = m.predict(X[te])
                times.append(m.fit_time_s)
                fallbacks.append(m.info.get("fallback"))
            self.r2_cv, self.rmse_cv = _scores(y[train], oof[train])
            self.cv_time = float(np.mean(times))
            self.cv_info = {"folds": len(folds), "fold_fit_time_s": [round(t, 4) for t in times]}
            if any(f is not None for f in fallbacks):
                self.cv_info["fallbacks"] = fallbacks
        except SurrogateFitError as e:
            self.error = str(e)
            self.test_pred = np.full(len(test), np.nan)
            self.r2_test = self.rmse_test = self.r2_cv = self.rmse_cv = self.cv_time = float("nan")
            self.cv_info = {"error": self.error}
        return self

    def rows(self, response, n_train, n_test, n_cv_train, selected):
        test_info = self.model.info if (self.model is not None and self.error is None) else {"error": self.error}
        fit_time = self.model.fit_time_s if self.error is None else float("nan")
        return [
            dict(response=response, model=self.name, split="test", r2=self.r2_test, rmse=self.rmse_test,
                 fit_time_s=fit_time, n_train=n_train, n_eval=n_test, selected=selected, info=_json(test_info)),
            dict(response=response, model=self.name, split="cv", r2=self.r2_cv, rmse=self.rmse_cv,
                 fit_time_s=self.cv_time, n_train=n_cv_train, n_eval=n_train, selected=selected,
                 info=_json(self.cv_info)),
        ]


def _select(candidates, criterion):
    """The candidate with the best finite test score (first in candidate order on ties), or None."""
    scored = [c for c in candidates if c.error is None and np.isfinite(c.r2_test)]
    if not scored:
        return None
    if criterion == "r2":
        return max(scored, key=lambda c: c.r2_test)
    return min(scored, key=lambda c: c.rmse_test)


def fit(responses: pd.DataFrame, section, ctx) -> FitOutput:
    """Fit, validate and select a metamodel per response.

    Parameters
    ----------
    responses : DataFrame
        The simulate stage's per-design table: sample_id, L1, L3, Dz, Dd [m],
        n [-], status, and the responses f1 [m/s^2], f2 [N], max_rms [m/s^2].
    section : FitSection
        candidates, responses, test_fraction, cv_folds, criterion,
        log_responses, seed.
    ctx : ModelContext
        ``lower``, ``upper``: the design bounds the surrogates scale with.

    Returns
    -------
    FitOutput

    Raises
    ------
    StageError
        Too few usable designs for the split and folds, or no candidate could
        be fitted for a response.
    """
    names = list(section.responses)
    data = usable_designs(responses, names, section.log_responses)
    n = len(data)
    need = max(MIN_ROWS, 2 * section.cv_folds)
    if n < need:
        raise StageError(f"fit: only {n} usable designs (status 'ok', finite {names}) of {len(responses)}; "
                         f"need >= {need} (fit.cv_folds={section.cv_folds}): sample more designs or look at "
                         "why simulations failed (responses.parquet: message)")
    train, test, folds = split_designs(n, section)
    n_cv_train = int(round(np.mean([len(tr) for tr, _ in folds])))
    X = data[list(DESIGN_VARIABLES)].to_numpy(float)
    ids = data["sample_id"].to_numpy(np.int64)
    regime = data["stop_contact"].to_numpy(bool) if "stop_contact" in data.columns else None

    validation, predictions, models, selection = [], [], {}, {}
    for response in names:
        y = data[response].to_numpy(float)
        cands = [_Candidate(name, section, ctx).evaluate(X, y, train, test, folds, regime)
                 for name in section.candidates]
        best = _select(cands, section.criterion)
        if best is None:
            errors = "; ".join(f"{c.name}: {c.error or 'non-finite predictions'}" for c in cands)
            raise StageError(f"fit: no candidate metamodel could be fitted to {response} ({errors})")
        for c in cands:
            validation += c.rows(response, len(train), len(test), n_cv_train, c is best)
            predictions.append(pd.DataFrame({"response": response, "model": c.name, "sample_id": ids[test],
                                             "split": "test", "actual": y[test], "predicted": c.test_pred}))
        predictions.append(pd.DataFrame({"response": response, "model": best.name, "sample_id": ids[train],
                                         "split": "train", "actual": y[train], "predicted": best.train_pred}))
        try:
            models[response] = best.new().fit(X, y, regime=regime)
        except SurrogateFitError as e:
            raise StageError(f"fit: refitting the selected {best.name} on all {n} designs of {response} failed: {e}"
                             ) from None
        selection[response] = {"model": best.name, **{k: jsonable(float(getattr(best, k))) for k in
                                                      ("r2_test", "rmse_test", "r2_cv", "rmse_cv")}}

    val = pd.DataFrame(validation, columns=VALIDATION_COLUMNS)
    val["selected"] = val["selected"].astype(bool)
    pred = pd.concat(predictions, ignore_index=True)[PREDICTION_COLUMNS]
    return FitOutput(validation=val, predictions=pred, models=models, selection=selection)


def run(inputs, section, ctx):
    """Stage adapter (:mod:`pipeline.graph`): ``responses.parquet`` -> ``validation.csv``, ``predictions.csv``,
    ``metamodels``."""
    out = fit(inputs["responses.parquet"], section, ctx)
    return {"validation.csv": out.validation, "predictions.csv": out.predictions,
            "metamodels": Metamodels(out.models, out.selection)}
