"""Metamodels of the responses, chosen by validation (paper Section 4.3; the fit stage).

For each response (``fit.responses``, by default every response of the
problem: the ISU's f1, f2, max_rms) every candidate of
``fit.candidates`` (:mod:`pipeline.surrogates`) is judged on data it did not
see, two ways:

- ``test``: fitted on the training split, scored on a seeded held-out split of
  ``test_fraction`` of the usable designs;
- ``cv``: ``cv_folds``-fold cross-validation inside the training split (shuffled,
  seeded), scored on the pooled out-of-fold predictions (so ``n_eval`` is the
  size of the training split); ``fit_time_s`` of a cv row is the mean per fold.
  Each fold's model is the training-split fit refitted to the fold's designs
  with ``cv_hyperparameters``: ``fixed`` (its hyperparameters kept, the model
  re-solved and its classifiers refitted: milliseconds), ``warm`` (optimised
  again from them) or ``search`` (from scratch); kinds without reusable
  hyperparameters refit from scratch in every mode.

A composed candidate (``gp_composed``) is fitted to the per-condition values
of the response (:meth:`pipeline.problem.Problem.composition`; the ISU's RMS
columns ``rms_T20_f1`` ... for f1 and max_rms, its side-force columns
``side_T20_f1`` ... for f2) with the per-condition regime labels (the ISU's
stop labels ``stop_T20_f1`` ...; without them every condition gets the
design-level label ``stop_contact``), and is scored, like every
candidate, on the response itself: its test and CV R^2 are those of the
composed f1, f2 or max_rms. Within a stage call each per-condition model is
fitted once for the responses that share it (f1 and max_rms).

Scores are R^2 and RMSE (scikit-learn) in the response's own units, also when
``log_responses`` fits log(y). The candidate with the best score on
``select_by`` (by default the CV: 4x the designs of the test split, so a less
noisy score; or the test split) by ``criterion`` (highest R^2 or lowest
RMSE) is selected and refitted on all usable designs with
``final_hyperparameters`` (by default ``fixed``: those of its training-split
fit, which the CV validated); that refit is the stage's model of the
response. The same split and folds serve every response and candidate.

Usable designs are those with status "ok" and finite values of every response
fitted; failed designs are left out (the simulate stage caps their share).

:func:`fit_metamodels` is the stage's computation without I/O; :func:`refit`
refits given metamodels to a new responses table without re-selecting (the
refine stage's rounds).

(A little over 400 lines: the validation protocol, the per-condition data it
hands the composed metamodels and the refit that reuses its choices are one
concept, and the refine stage needs them to stay in step.)
"""
from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..errors import StageError
from ..jsonable import jsonable
from ..problem import problem_features
from . import COMPOSED, Composition, SurrogateFitError, make_surrogate, shared_fits
from .featured import OnFeatures
from .training_data import (MIN_ROWS, MIN_TEST_ROWS, ResponseData, condition_data, fitted_responses,  # noqa: F401
                            response_data, split_designs, usable_designs)  # (the fit stage's API, re-exported)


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
        One row per response x candidate x split ("test", "cv"; "refit" from
        :func:`refit`): :data:`VALIDATION_COLUMNS`; ``info`` is the fit's
        details as JSON (hyperparameters, conditioning and fallbacks, the
        regimes, errors).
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


def _scores(actual, predicted):
    """(R^2, RMSE) or NaNs when a prediction is not finite."""
    from sklearn.metrics import mean_squared_error, r2_score

    if not np.all(np.isfinite(predicted)):
        return float("nan"), float("nan")
    return float(r2_score(actual, predicted)), float(np.sqrt(mean_squared_error(actual, predicted)))


def _json(obj):
    return json.dumps(jsonable(obj), sort_keys=True, default=str)


def _new(name, response, section, problem):
    """An unfitted candidate; on the problem's features (:class:`~.featured.OnFeatures`) with ``fit.inputs``
    "features" when the problem names them."""
    comp = problem.composition(response) if name in COMPOSED else None
    composition = None if comp is None else Composition(response, comp.prefix.rstrip("_"), comp.function)
    features = problem_features(problem) if section.inputs == "features" else None
    lower, upper = (problem.space.lower, problem.space.upper) if features is None else (features.lower,
                                                                                       features.upper)
    model = make_surrogate(name, lower, upper, seed=section.seed, log_response=section.log_responses,
                           composition=composition, regime_reading=section.regime_reading)
    return model if features is None else OnFeatures(model, features)


class _Candidate:
    """One candidate on one response: its training-split fit, its test score and its cross-validation."""

    def __init__(self, name, response, section, problem):
        self.name, self.response, self.section, self.problem = name, response, section, problem

    def new(self):
        return _new(self.name, self.response, self.section, self.problem)

    def _fail(self, error, n_test):
        self.error, self.model = error, None
        self.test_pred = np.full(n_test, np.nan)
        self.r2_test = self.rmse_test = self.r2_cv = self.rmse_cv = self.cv_time = float("nan")
        self.cv_info = {"error": error}
        return self

    def evaluate(self, d: ResponseData, train, test, folds):
        self.error = None
        if self.name in COMPOSED and d.conditions is None:
            return self._fail(f"{self.name}: {d.note}", len(test))
        try:
            self.model = self.new().fit(d.X[train], d.y[train], **d.rows(train))
            self.test_pred = self.model.predict(d.X[test])
            self.train_pred = self.model.predict(d.X[train])
            self.r2_test, self.rmse_test = _scores(d.y[test], self.test_pred)
            oof = np.empty(len(d.y))
            times, fallbacks = [], []
            for tr, te in folds:
                m = self.model.refit(d.X[tr], d.y[tr], **d.rows(tr), hyperparameters=self.section.cv_hyperparameters)
                oof[te] = m.predict(d.X[te])
                times.append(m.fit_time_s)
                fallbacks.append(m.info.get("fallback"))
            self.r2_cv, self.rmse_cv = _scores(d.y[train], oof[train])
            self.cv_time = float(np.mean(times))
            self.cv_info = {"folds": len(folds), "fold_fit_time_s": [round(t, 4) for t in times],
                            "hyperparameters": self.section.cv_hyperparameters if self.model.hyperparameters()
                            is not None else "search (no hyperparameters to reuse)"}
            if any(f is not None for f in fallbacks):
                self.cv_info["fallbacks"] = fallbacks
        except SurrogateFitError as e:
            return self._fail(str(e), len(test))
        return self

    def score(self, split, criterion):
        """The candidate's score to maximise on ``split`` ("test" or "cv")."""
        value = getattr(self, f"{criterion}_{split}")
        return value if criterion == "r2" else -value

    def rows(self, n_train, n_test, n_cv_train, selected, note):
        ok = self.model is not None and self.error is None
        test_info = {**self.model.info, "conditions_from": note} if ok and self.name in COMPOSED else (
            self.model.info if ok else {"error": self.error})
        fit_time = self.model.fit_time_s if ok else float("nan")
        common = dict(response=self.response, model=self.name, selected=selected)
        return [
            dict(common, split="test", r2=self.r2_test, rmse=self.rmse_test, fit_time_s=fit_time, n_train=n_train,
                 n_eval=n_test, info=_json(test_info)),
            dict(common, split="cv", r2=self.r2_cv, rmse=self.rmse_cv, fit_time_s=self.cv_time, n_train=n_cv_train,
                 n_eval=n_train, info=_json(self.cv_info)),
        ]


def _select(candidates, split, criterion):
    """The candidate with the best finite score on ``split`` (first in candidate order on ties), or None."""
    scored = [c for c in candidates if c.error is None and np.isfinite(c.score(split, criterion))]
    return max(scored, key=lambda c: c.score(split, criterion)) if scored else None


def _usable(responses, section, problem):
    names = list(fitted_responses(section, problem))
    data = usable_designs(responses, names, section.log_responses, problem.space.names)
    need = max(MIN_ROWS, 2 * section.cv_folds)
    if len(data) < need:
        raise StageError(f"fit: only {len(data)} usable designs (status 'ok', finite {names}) of {len(responses)}; "
                         f"need >= {need} (fit.cv_folds={section.cv_folds}): sample more designs or look at "
                         "why simulations failed (responses.parquet: message)")
    return data


def _fit_response(response, data, train, test, folds, section, problem):
    """Validation rows, prediction frames, the selected model refit on all designs, its selection entry."""
    d = response_data(data, response, problem)
    ids = data["sample_id"].to_numpy(np.int64)
    cands = [_Candidate(name, response, section, problem).evaluate(d, train, test, folds) for name in section.candidates]
    best = _select(cands, section.select_by, section.criterion)
    if best is None:
        errors = "; ".join(f"{c.name}: {c.error or 'non-finite predictions'}" for c in cands)
        raise StageError(f"fit: no candidate metamodel could be fitted to {response} ({errors})")
    n_cv_train = int(round(np.mean([len(tr) for tr, _ in folds])))
    rows = [r for c in cands for r in c.rows(len(train), len(test), n_cv_train, c is best, d.note)]
    preds = [pd.DataFrame({"response": response, "model": c.name, "sample_id": ids[test], "split": "test",
                           "actual": d.y[test], "predicted": c.test_pred}) for c in cands]
    preds.append(pd.DataFrame({"response": response, "model": best.name, "sample_id": ids[train], "split": "train",
                               "actual": d.y[train], "predicted": best.train_pred}))
    try:
        model = best.model.refit(d.X, d.y, **d.rows(slice(None)), hyperparameters=section.final_hyperparameters)
    except SurrogateFitError as e:
        raise StageError(f"fit: refitting the selected {best.name} on all {len(d.y)} designs of {response} failed: "
                         f"{e}") from None
    entry = {"model": best.name, "selected_by": f"{section.select_by} {section.criterion}",
             **{k: jsonable(float(getattr(best, k))) for k in ("r2_test", "rmse_test", "r2_cv", "rmse_cv")}}
    return rows, preds, model, entry


def response_groups(responses, problem):
    """The responses in groups that share per-condition fits: those composed of the same quantity together.

    The ISU's f1 and max_rms are both made of the conditions' RMS
    (:meth:`~pipeline.problem.Problem.composition`), so one group fits each
    RMS Kriging once for both; f2 (the side force) is another. Groups run in parallel processes (``fit.n_jobs``); every fit is
    deterministic, so the results do not depend on the grouping.
    """
    groups = {}
    for r in responses:
        comp = problem.composition(r)
        groups.setdefault(r if comp is None else comp.prefix, []).append(r)
    return list(groups.values())


def _fit_group(group, data, train, test, folds, section, problem):
    """:func:`_fit_response` of each response of ``group``, sharing identical fits."""
    with shared_fits():
        return {r: _fit_response(r, data, train, test, folds, section, problem) for r in group}


def fit_metamodels(responses: pd.DataFrame, section, problem) -> FitOutput:
    """Fit, validate and select a metamodel per response (the fit stage without I/O).

    Parameters
    ----------
    responses : DataFrame
        The simulate stage's per-design table: sample_id, L1, L3, Dz, Dd [m],
        n [-], status, the responses f1 [m/s^2], f2 [N], max_rms [m/s^2],
        stop_contact, and the per-condition columns (``rms_T20_f1`` ...,
        optionally ``side_T20_f1`` ... and ``stop_T20_f1`` ...).
    section : FitSection
    problem : Problem
        ``lower``, ``upper`` (the bounds the surrogates scale with),
        ``condition_labels()`` and ``study`` (lambda, deviation: the
        composition of f1).

    Returns
    -------
    FitOutput
        Deterministic for a given ``section.seed`` (up to ``fit_time_s``).

    Raises
    ------
    StageError
        Too few usable designs for the split and folds, or no candidate could
        be fitted for a response.
    """
    data = _usable(responses, section, problem)
    train, test, folds = split_designs(len(data), section)
    groups = response_groups(fitted_responses(section, problem), problem)
    if section.n_jobs > 1 and len(groups) > 1:
        from joblib import Parallel, delayed

        parts = Parallel(n_jobs=min(section.n_jobs, len(groups)))(
            delayed(_fit_group)(g, data, train, test, folds, section, problem) for g in groups)
    else:
        parts = [_fit_group(g, data, train, test, folds, section, problem) for g in groups]
    fitted = {r: out for part in parts for r, out in part.items()}
    validation, predictions, models, selection = [], [], {}, {}
    for response in fitted_responses(section, problem):  # the configured order, whatever the groups
        rows, preds, models[response], selection[response] = fitted[response]
        validation += rows
        predictions += preds
    val = pd.DataFrame(validation, columns=VALIDATION_COLUMNS)
    val["selected"] = val["selected"].astype(bool)
    pred = pd.concat(predictions, ignore_index=True)[PREDICTION_COLUMNS]
    return FitOutput(validation=val, predictions=pred, models=models, selection=selection)



def refit(models, responses: pd.DataFrame, section, problem, hyperparameters="warm") -> FitOutput:
    """Refit given metamodels to a (larger) responses table, keeping each response's selected kind.

    Parameters
    ----------
    models : FitOutput, Metamodels or dict
        Response -> fitted metamodel (e.g. the ``metamodels`` artifact as read
        back); every response in it is refitted.
    responses : DataFrame
        As for :func:`fit_metamodels` (the training data plus the new designs).
    section : FitSection
        ``log_responses`` and ``seed`` as for the original fit.
    problem : Problem
    hyperparameters : {"warm", "fixed", "search"}
        Start each fit from the given model's hyperparameters (``warm``), keep
        them (``fixed``) or fit from scratch (``search``).

    Returns
    -------
    FitOutput
        ``models`` the refitted metamodels; ``selection`` the given one (when
        ``models`` carries one) with ``n_train`` and ``refit`` added;
        ``validation`` one row per response, split "refit" (fit time, designs,
        the fit's info; no held-out score: r2 and rmse NaN); ``predictions``
        empty.
    """
    given = models.models if isinstance(models, FitOutput) else models
    old_selection = getattr(models, "selection", None) or {}
    data = usable_designs(responses, list(given), section.log_responses, problem.space.names)
    new, selection, rows = {}, {}, []
    with shared_fits():
        for response, model in given.items():
            d = response_data(data, response, problem)
            try:
                new[response] = model.refit(d.X, d.y, regime=d.regime, conditions=d.conditions,
                                            hyperparameters=hyperparameters)
            except SurrogateFitError as e:
                raise StageError(f"fit: refitting {model.name} to {len(d.y)} designs of {response} failed: {e}"
                                 ) from None
            m = new[response]
            selection[response] = {**old_selection.get(response, {"model": m.name}), "n_train": m.n_train,
                                   "refit": hyperparameters}
            rows.append(dict(response=response, model=m.name, split="refit", r2=np.nan, rmse=np.nan,
                             fit_time_s=m.fit_time_s, n_train=m.n_train, n_eval=0, selected=True, info=_json(m.info)))
    return FitOutput(validation=pd.DataFrame(rows, columns=VALIDATION_COLUMNS),
                     predictions=pd.DataFrame(columns=PREDICTION_COLUMNS), models=new, selection=selection)
