"""The refine stage: adaptive infill between optimize and verify, and the recommendation on verified facts.

A metamodel fitted on a space-filling sample is least trustworthy where the
optimizer takes it: at the edge of the front it predicts, next to a regime
boundary. Each round, as surrogate-assisted optimizers do (SSA-NSGA-II, EGO,
Dakota's surrogate-based optimization):

1. a batch of ``batch_size`` designs, each with the reason it was added
   (``infill.parquet`` column ``reason``, counted per round in
   ``refine_history.csv``):

   - ``proposal``: the metamodels' chosen point (the selection rule on the
     predicted front), when new;
   - ``miss``: up to ``miss_designs`` designs around each proposal of the
     previous round that the full model refuted (its error above
     ``tol_f1`` / ``tol_f2``): perturbations of it, farthest apart, so the
     refit sees the regime it hides;
   - ``boundary``: when a metamodel exposes ``predict_proba_regime(X)`` (a
     regime classifier), up to ``boundary_designs`` designs near the front
     whose predicted probability of the stop regime lies in
     ``uncertain_band``;
   - ``front``: the rest from the predicted front and from the front of
     NSGA-II on the metamodels' lower confidence bounds (prediction -
     ``optimism`` x std: where the metamodels are unsure, a corner the sample
     hardly saw, the bound promises more; SMS-EGO's criterion), each the one
     whose bound adds the most hypervolume to the verified front together
     with the picks before it (:func:`pipeline.moo.infill.hypervolume_picks`),
     at least :data:`FRONT_MIN_DISTANCE` from every design simulated or
     planned; then, when none adds :data:`FRONT_MIN_GAIN` of it, points
     spread along the predicted front.

   Designs already simulated are skipped;
2. the full model on them, in parallel batches of the simulate stage, each
   round checkpointed in a store of its own (a rerun after ``kill -9``
   recomputes only the missing batches and ends with the same result);
3. the verdict of the round: the relative error at the proposal,
   (prediction - full model) / full model, with the prediction made BEFORE
   the point was simulated (by the metamodels of the previous round), and
   the hypervolume of the verified front (the non-dominated feasible designs
   among every design simulated so far, full-model values, reference point
   by the audit section's rule, :func:`pipeline.moo.reference_from`). A
   design planned on a prediction (the proposal, a front design) whose
   full-model value misses it by more than the tolerance is refuted: a zone
   of radius ``refuted_radius`` (Euclidean, designs scaled to the unit cube;
   doubled for every earlier refuted design within twice that, since misses
   that gather mark a region) around it is excluded from the later
   optimisations (one constraint more) for as long as the refitted
   metamodels still mispredict the refuted design itself, so they cannot
   propose the region again at the value it was refuted at; a refuted
   proposal's neighbourhood gets ``miss`` designs next round;
4. unless it stops: the metamodels refit on every design so far (with the
   fit's hyperparameters, ``hyperparameters: fixed``; after a refuted
   proposal ``hyperparameters_after_miss: warm``: the Kriging length scales
   optimised again from the current ones and the regime classifier's form
   chosen again by its inner cross-validation, since both were fitted where
   the hidden regime had not been seen; a regime model that gains a regime
   of :data:`~pipeline.surrogates.regime.REGIME_MIN_DESIGNS` designs splits),
   NSGA-II and the polish rerun on them from the last front padded with
   random designs, ``n_gen`` generations.

It stops when every objective's error is within its tolerance AND the
hypervolume grew by less than ``hv_share`` in the round (``converged``), or
when ``max_rounds`` rounds or ``max_designs`` infill designs are spent
(``budget``).

Then the metamodels propose and the full model decides. A front check
simulates ``verify.front_points`` points spread along the last predicted
front (those not simulated yet: the points the verify stage checks), and the
**recommendation** is the selection rule (``optimize.selection``) applied to
the verified front of every design the run simulated (samples, infill, front
check), with the **decision set**: the verified-front designs within
``optimize.decision_share`` of the front's range of it in every objective.
``optimum.json`` holds the recommendation (its full-model values, the final
metamodels' predictions at it) and, under ``proposal``, the metamodels' last
proposal with its verification. ``max_rounds: 0`` turns the rounds off (the
proposal and the front are the initial ones); the front check and the
recommendation still run.
"""
from __future__ import annotations

import hashlib
import time

import numpy as np
import pandas as pd

from ..jsonable import jsonable
from ..model.parameters import BASELINE_DESIGN, DESIGN_VARIABLES, INTEGER_VARIABLES, PAPER_OPTIMUM_DESIGN
from ..model.study import OBJECTIVES, RESPONSES, crank_length_of, evaluate_designs
from ..moo import decision_set, hypervolume, reference_from, spread_indices, verified_front
from ..moo.infill import farthest_picks, hypervolume_picks, is_new, zone_radius
from .fit import Metamodels, refit
from .optimize import SurrogateStudy, front_rows, make_scalarization, optimistic_front, optimize
from .simulate import simulate, study_frames

#: Designs per worker call of the round's simulations (a round is small: one or two designs per call).
INFILL_CHUNK = 2
#: Perturbations searched per design for boundary and miss designs, and their step [bound-widths].
BOUNDARY_PERTURBATIONS = 32
BOUNDARY_STEP = 0.05
#: Perturbations of each verified-front design among the front candidates, and their step [bound-widths]:
#: the metamodels are most accurate next to designs they were trained on, so these gains can be trusted.
LOCAL_PERTURBATIONS = 16
LOCAL_STEP = 0.02
#: Front designs of a round lie at least this far (max-norm, bound-widths) from every design simulated or
#: planned, and each adds more than this share of the verified front's hypervolume (its bound's gain).
FRONT_MIN_DISTANCE = 0.01
FRONT_MIN_GAIN = 1e-4
#: Why a design was added (``infill.parquet`` ``reason``), in the order a round plans them.
REASONS = ("proposal", "miss", "boundary", "front", "front_check", "final")

OBJ = tuple(o.name for o in OBJECTIVES)
HISTORY_COLUMNS = ["round", "designs_added", *(f"added_{r}" for r in REASONS[:4]), "designs_simulated",
                   *(c for o in OBJ for c in (f"{o}_pred", f"{o}_full", f"rel_error_{o}")), "within_tolerance",
                   "refuted", "refuted_front", "refuted_total", "hypervolume", "hv_rel_change", "status", "added", "simulate_time_s",
                   "refit_time_s", "optimize_time_s", "time_s"]


def tolerances(section):
    """Objective name -> the refine section's relative tolerance (``tol_<name>``; a missing one is an error)."""
    missing = [o for o in OBJ if not hasattr(section, f"tol_{o}")]
    if missing:
        raise ValueError(f"refine has no tolerance for objective(s) {', '.join(missing)} (tol_<name>)")
    return {o: float(getattr(section, f"tol_{o}")) for o in OBJ}


# --------------------------------------------------------------------------- designs

def _unit(X, ctx):
    return (np.atleast_2d(np.asarray(X, float)) - ctx.lower) / (ctx.upper - ctx.lower)


def _perturbations(X_centres, ctx, section, rng, n=BOUNDARY_PERTURBATIONS, step=BOUNDARY_STEP):
    """``n`` normal steps of ``step`` bound-widths around each centre in the continuous variables (the integer
    ones kept), clipped to the bounds, with L2 within its limits."""
    cont = np.array([v not in INTEGER_VARIABLES for v in DESIGN_VARIABLES])
    U0 = np.repeat(_unit(X_centres, ctx), n, axis=0)
    U = np.clip(U0 + cont * rng.normal(0.0, step, U0.shape), 0.0, 1.0)
    X = ctx.lower + U * (ctx.upper - ctx.lower)
    L2 = crank_length_of(X, ctx.params)
    with np.errstate(invalid="ignore"):
        ok = (L2 >= ctx.study.L2_min) & (L2 <= ctx.study.L2_max)
    return U[ok], X[ok]


def regime_classifier(models):
    """The first metamodel (the objectives first) that predicts the probability of the stop regime, or None."""
    for name in (*OBJ, *models):
        if name in models and callable(getattr(models[name], "predict_proba_regime", None)):
            return models[name]
    return None


def boundary_candidates(model, X_front, k, known_U, section, ctx, round_no):
    """Up to ``k`` designs near the front whose stop-regime probability is in ``section.uncertain_band``.

    Perturbations of the front designs (:func:`_perturbations`); the first is
    the most uncertain (p nearest 0.5), each next one the farthest from those
    already picked and from ``known_U`` (scaled designs already simulated or
    planned).
    """
    if k <= 0 or not len(X_front):
        return np.empty((0, len(DESIGN_VARIABLES)))
    U, X = _perturbations(X_front, ctx, section, np.random.default_rng([section.seed, round_no]))
    p = np.asarray(model.predict_proba_regime(X), float).reshape(-1)
    lo, hi = section.uncertain_band
    with np.errstate(invalid="ignore"):
        ok = (p >= lo) & (p <= hi) & is_new(U, known_U)
    U, p = U[ok], p[ok]
    picked = farthest_picks(U, k, known_U, first=int(np.argmin(np.abs(p - 0.5))) if len(p) else None)
    return ctx.lower + U[picked] * (ctx.upper - ctx.lower)


def miss_candidates(X_miss, k, known_U, section, ctx, round_no):
    """Up to ``k`` designs around the refuted design ``X_miss``, farthest apart from each other and the known."""
    if k <= 0:
        return np.empty((0, len(DESIGN_VARIABLES)))
    U, _ = _perturbations(np.atleast_2d(X_miss), ctx, section, np.random.default_rng([section.seed, round_no, 1]))
    U = U[is_new(U, known_U)]
    return ctx.lower + U[farthest_picks(U, k, known_U)] * (ctx.upper - ctx.lower)


class _Batch:
    """Designs planned for a round with their reasons and predictions, distinct from each other and from those
    simulated."""

    def __init__(self, known_U, ctx):
        self.known, self.ctx, self.X, self.reasons, self.preds = known_U, ctx, [], [], []

    def taken(self):
        """Scaled designs simulated or planned."""
        return np.vstack([self.known, _unit(self.X, self.ctx)]) if self.X else self.known

    def add(self, x, reason, pred=None, tol=None):
        """Plan design ``x`` unless a design simulated or planned lies within ``tol`` (max-norm, bound-widths;
        default: the same design); ``pred``: the metamodels' objectives at it. True when added."""
        if is_new(_unit(x, self.ctx), self.taken(), *(() if tol is None else (tol,)))[0]:
            self.X.append(np.asarray(x, float))
            self.reasons.append(reason)
            self.preds.append(pred)
            return True
        return False

    def designs(self):
        return np.array(self.X).reshape(-1, len(DESIGN_VARIABLES))


def _front_picks(batch, candidates, verified_F, ref, want, label="front", spread=True):
    """The round's ``front`` designs: the largest hypervolume gains of the candidates' bounds, then a spread.

    ``candidates``: (X, bounds, predictions, n_predicted) of the predicted
    front (its first ``n_predicted`` rows) and of the optimistic one
    (:func:`pipeline.stages.optimize.optimistic_front`), with their lower
    confidence bounds and predictions. Candidates within
    :data:`FRONT_MIN_DISTANCE` of a design simulated or planned are left out.
    """
    X, F, P, n_pred = candidates
    U = _unit(X, batch.ctx) if len(X) else np.empty((0, len(DESIGN_VARIABLES)))
    new = np.flatnonzero(is_new(U, batch.taken(), FRONT_MIN_DISTANCE)) if len(X) else np.array([], int)
    min_gain = FRONT_MIN_GAIN * hypervolume(verified_F, ref)
    rows, gains = hypervolume_picks(F[new], verified_F, ref, want, min_gain, U[new], FRONT_MIN_DISTANCE)
    for r, g in zip(rows, gains):
        batch.add(X[new[r]], f"{label}: hypervolume gain {g:.4g} by the metamodels' bound", P[new[r]])
    rest = want - len(rows) if spread else 0
    Fp = P[:n_pred]
    for j in range(max(rest, 1), n_pred + 1 if rest > 0 else 0):  # widen the spread until enough points are new
        trial = _Batch(batch.taken(), batch.ctx)
        spread = [i for i in spread_indices(Fp, j) if trial.add(X[i], "", tol=FRONT_MIN_DISTANCE)]
        if len(spread) >= rest or j == n_pred:
            for i in [spread[r] for r in spread_indices(Fp[spread], rest)] if spread else []:
                batch.add(X[i], f"{label}: spread along the predicted front", P[i])
            break


def plan_round(models, pareto, optimum, data, misses, m, section, ctx, round_no, ref, exclude=None):
    """The round's designs (the proposal first) and their reasons.

    Parameters
    ----------
    misses : list of dict
        The previous round's refuted proposals (``design`` in natural units, ``sample_id``).

    Returns
    -------
    X : ndarray, shape (<= m, d)
    reasons : list of str
        One per row of X; each starts with one of :data:`REASONS`.
    proposal_is_new : bool
        False when the proposal was simulated before (it is then not in X,
        and the round has no fresh prediction to judge).
    """
    batch = _Batch(_unit(data[list(DESIGN_VARIABLES)].to_numpy(float), ctx), ctx)
    proposal_is_new = batch.add([float(optimum["design"][v]) for v in DESIGN_VARIABLES], "proposal",
                                np.array([optimum.get(f"{o}_pred") for o in OBJ], float))
    for miss in misses:
        for x in miss_candidates(miss["design"], min(section.miss_designs, m - len(batch.X)), batch.taken(),
                                 section, ctx, round_no):
            batch.add(x, f"miss: near the refuted proposal (sample {miss['sample_id']})")
    clf = regime_classifier(models)
    X_front = pareto[list(DESIGN_VARIABLES)].to_numpy(float)
    if clf is not None:
        B = boundary_candidates(clf, X_front, min(section.boundary_designs, m - len(batch.X)), batch.taken(),
                                section, ctx, round_no)
        for x, p in zip(B, np.asarray(clf.predict_proba_regime(B), float).reshape(-1) if len(B) else []):
            batch.add(x, f"boundary: predicted stop probability {p:.2f}")
    rows = verified_front(data, OBJ, DESIGN_VARIABLES)
    if m - len(batch.X) > 0:
        cand = _candidates(models, pareto, data[list(DESIGN_VARIABLES)].to_numpy(float)[rows], section, ctx, exclude,
                           (round_no, 2))
        _front_picks(batch, cand, data[list(OBJ)].to_numpy(float)[rows], ref, m - len(batch.X))
    return batch.designs(), batch.reasons, batch.preds, proposal_is_new


def _candidates(models, pareto, verified_X, section, ctx, exclude, seed):
    """The front designs' candidates: (X, lower confidence bounds, predictions, rows of the predicted front).

    The predicted front, the front of NSGA-II on the bounds (``refine.optimism``
    > 0; from the predicted one, ``refine.n_gen`` generations) and
    :data:`LOCAL_PERTURBATIONS` perturbations of each verified-front design
    (``verified_X``) that the metamodels predict feasible.
    """
    X = pareto[list(DESIGN_VARIABLES)].to_numpy(float)
    parts = [X]
    if section.optimism and len(X):
        parts.append(optimistic_front(models, ctx.config.optimize, ctx, X, section.n_gen, exclude,
                                      section.optimism)[0])
    if len(verified_X):
        _, local = _perturbations(verified_X, ctx, section, np.random.default_rng([section.seed, *seed]),
                                  LOCAL_PERTURBATIONS, LOCAL_STEP)
        ok = np.all(SurrogateStudy(models, ctx, exclude=exclude).evaluate(local)["G"] <= 0.0, axis=1) \
            if len(local) else np.zeros(0, bool)
        parts.append(local[ok])
    Xa = np.vstack(parts)
    mean = SurrogateStudy(models, ctx).evaluate(Xa)
    bound = SurrogateStudy(models, ctx, optimism=section.optimism).evaluate(Xa) if section.optimism else mean
    return Xa, np.column_stack([bound[o] for o in OBJ]), np.column_stack([mean[o] for o in OBJ]), len(X)


# --------------------------------------------------------------------------- full model, metamodels

def simulate_round(X, reasons, first_id, round_no, section, ctx, stores):
    """Full-model responses of the round's designs (sample ids from ``first_id``, ``reason`` per row), resumable.

    The round's store is keyed by a digest of its designs, so a rerun that
    plans the same designs resumes its finished batches.
    """
    samples = pd.DataFrame(X, columns=list(DESIGN_VARIABLES))
    samples.insert(0, "sample_id", np.arange(first_id, first_id + len(X), dtype=np.int64))
    plan = hashlib.sha256(np.ascontiguousarray(X, dtype=float).tobytes()).hexdigest()[:16]
    store = stores.round(round_no, plan, INFILL_CHUNK)
    sim_section = ctx.config.simulate.model_copy(update={"n_jobs": section.n_jobs, "batch_size": INFILL_CHUNK,
                                                         "progress": False})
    _, resp = simulate(samples, sim_section, ctx, store)
    resp["round"] = np.int64(round_no)
    resp["reason"] = pd.Series(list(reasons), dtype=object).astype(str).to_numpy()
    return resp


def baseline_objectives(ctx):
    """The baseline design's (Table A1) full-model objectives, shape (n_obj,)."""
    result = evaluate_designs([BASELINE_DESIGN], ctx.study, ctx.params, eos=ctx.eos, ride_settings=ctx.ride)
    _, resp = study_frames(result, ctx, [0])
    return resp[list(OBJ)].to_numpy(float)[0]


def refit_models(models, data, ctx, hyperparameters="fixed"):
    """The metamodels of every response refit on ``data`` (the designs simulated so far).

    :func:`pipeline.stages.fit.refit`: each response keeps the kind the fit
    stage selected and the given fit's hyperparameters (``"fixed"``, the
    default ``refine.hyperparameters``: ten designs more do not move a
    length scale fitted on hundreds; a round's refit takes ~1 s instead of
    ~12 s) or starts their search from them (``"warm"``), with the fit
    stage's settings (``ctx.config.fit``).
    """
    out = refit(models, data, ctx.config.fit, ctx, hyperparameters=hyperparameters)
    return Metamodels(out.models, out.selection)


def _front_hv(table, ref):
    return hypervolume(table[list(OBJ)].to_numpy(float)[verified_front(table, OBJ, DESIGN_VARIABLES)], ref)


# --------------------------------------------------------------------------- the rounds

def _verdict(optimum, resp, proposal_is_new, hv, hv_prev, tol):
    """The history fields of a round that judge it: the errors at the proposal and the hypervolume."""
    row = {}
    within = proposal_is_new
    for o in OBJ:
        pred = float(optimum[f"{o}_pred"]) if optimum.get(f"{o}_pred") is not None else float("nan")
        full = float(resp[o].iloc[0]) if proposal_is_new else float("nan")
        err = (pred - full) / full if proposal_is_new and full != 0 else float("nan")
        row.update({f"{o}_pred": pred, f"{o}_full": full, f"rel_error_{o}": err})
        within = within and bool(abs(err) <= tol[o])
    change = (hv - hv_prev) / hv_prev if hv_prev > 0 else (0.0 if hv == hv_prev else float("inf"))
    row.update(within_tolerance=bool(within), refuted=bool(proposal_is_new and not within), hypervolume=hv,
               hv_rel_change=change)
    return row


def _stopping(row, added, section, tol):
    """(status, reason) after a round: ``converged``, ``budget`` or (None, None) to go on."""
    k = row["round"]
    if row["within_tolerance"] and row["hv_rel_change"] < section.hv_share:
        return "converged", (f"round {k}: errors at the proposal within "
                             f"{', '.join(f'tol_{o} = {t:g}' for o, t in tol.items())} and hypervolume change "
                             f"{row['hv_rel_change']:.2%} < hv_share = {section.hv_share:.2%}")
    if k == section.max_rounds or added >= section.max_designs or not row["designs_added"]:
        spent = (f"max_rounds = {section.max_rounds} rounds" if k == section.max_rounds else
                 f"max_designs = {section.max_designs} infill designs" if row["designs_added"] else
                 "the new designs of the front")
        return "budget", f"round {k}: {spent} spent before the errors and the hypervolume met their tolerances"
    return None, None


def _added(reasons, first_id):
    """The history's account of a round's designs: per reason, the sample ids it added."""
    parts = []
    for r in REASONS:
        ids = [str(first_id + i) for i, why in enumerate(reasons) if why.split(":")[0] == r]
        if ids:
            parts.append(f"{r} {','.join(ids)}")
    return "; ".join(parts)


def _refuted(X, preds, resp, refuted, round_no, ctx, section, tol):
    """The round's designs planned on a prediction (the proposal, the front designs) that the full model
    refuted: an error above the tolerance in some objective. Each gets a zone (:func:`zone_radius`)."""
    out = []
    for i, pred in enumerate(preds):
        if pred is None or resp["status"].iloc[i] != "ok":
            continue
        full = resp[list(OBJ)].iloc[i].to_numpy(float)
        if np.all(np.abs(np.asarray(pred, float) - full) <= np.array([tol[o] for o in OBJ]) * np.abs(full)):
            continue
        u = _unit(X[i], ctx)[0]
        out.append({"design": X[i], "U": u, "sample_id": int(resp["sample_id"].iloc[i]), "round": round_no,
                    "reason": resp["reason"].iloc[i].split(":")[0], "full": dict(zip(OBJ, map(float, full))),
                    "radius": zone_radius(u, [r["U"] for r in refuted + out], section.refuted_radius)})
    return out


def _still_refuted(refuted, models, tol):
    """The refuted designs the refitted metamodels still mispredict (beyond a tolerance) at the refuted
    design itself: their zones stay closed; where the metamodels have learned the value, the zone opens."""
    if not refuted:
        return []
    X = np.array([r["design"] for r in refuted], float)
    wrong = np.zeros(len(refuted), bool)
    for o in OBJ:
        pred = np.asarray(models[o].predict(X), float).reshape(-1)
        full = np.array([r["full"][o] for r in refuted], float)
        wrong |= ~(np.abs(pred - full) <= tol[o] * np.abs(full))
    return [r for r, w in zip(refuted, wrong) if w]


def _exclusion(zones):
    return (np.array([z["U"] for z in zones]).reshape(-1, len(DESIGN_VARIABLES)),
            np.array([z["radius"] for z in zones], float))


def refine(responses, models, pareto, optimum, section, ctx, full_model):
    """The infill rounds, the front check and the recommendation (module docstring).

    Parameters
    ----------
    responses : DataFrame
        The simulate stage's per-design table (the samples).
    models : dict
        Response -> the fit stage's metamodel (``metamodels_initial``).
    pareto, optimum : DataFrame, dict
        The optimize stage's front and optimum on ``models``.
    section : RefineSection
    ctx : ModelContext
        ``ctx.config.fit`` and ``ctx.config.optimize`` drive the refits and
        reoptimisations, ``ctx.config.audit`` the hypervolume's reference point.
    full_model : callable
        ``full_model(X, reasons, first_id, round_no) -> DataFrame``: the
        full-model responses of designs X (the responses' columns, ``round``
        and ``reason``); the stage passes :func:`simulate_round` on its
        checkpoint stores.

    Returns
    -------
    infill, history, models, pareto, optimum
        ``infill``: the added designs (the responses' columns + ``round`` and
        ``reason``); ``history``: :data:`HISTORY_COLUMNS`, one row per round;
        the final metamodels, front and the ``optimum.json`` record
        (:func:`_record`).
    """
    tol = tolerances(section)
    ref, rule, _ = reference_from(ctx.config.audit, lambda: baseline_objectives(ctx))
    data = responses.copy()
    hv_prev = hv0 = _front_hv(data, ref)
    next_id = int(responses["sample_id"].max()) + 1 if len(responses) else 0
    infill, history, refuted, misses = [], [], [], []
    status, reason, added = "off", "refine.max_rounds = 0: the rounds are off (the proposal is the initial one)", 0
    for k in range(1, section.max_rounds + 1):
        t0 = time.perf_counter()
        m = min(section.batch_size, section.max_designs - added)
        X, why, preds, proposal_is_new = plan_round(models, pareto, optimum, data, misses, m, section, ctx, k,
                                                    ref, exclude=_exclusion(_still_refuted(refuted, models, tol)))
        resp = full_model(X, why, next_id, k) if len(X) else data.iloc[:0].assign(round=np.int64(k), reason="")
        t_sim = time.perf_counter() - t0
        row = {"round": k, "designs_added": len(X),
               **{f"added_{r}": sum(w.split(":")[0] == r for w in why) for r in REASONS[:4]},
               "added": _added(why, next_id)}
        next_id += len(X)
        added += len(X)
        infill.append(resp)
        data = pd.concat([data, resp.drop(columns=["round", "reason"])], ignore_index=True)
        hv = _front_hv(data, ref)
        row.update(designs_simulated=len(data), **_verdict(optimum, resp, proposal_is_new, hv, hv_prev, tol))
        new_refuted = _refuted(X, preds, resp, refuted, k, ctx, section, tol)
        misses = [r for r in new_refuted if r["reason"] == "proposal"]  # their neighbourhoods: next round's
        refuted += new_refuted
        row["refuted_front"] = sum(r["reason"] != "proposal" for r in new_refuted)
        row["refuted_total"] = len(refuted)
        hv_prev = hv
        t_fit = t_opt = 0.0
        status, reason = _stopping(row, added, section, tol)
        if status is None:
            t1 = time.perf_counter()
            # after a miss the hyperparameters (and the classifier's form) fitted where the regime was unseen are
            # searched again from the current ones: the metamodels learn from it, not only their data
            models = refit_models(models, data, ctx, section.hyperparameters_after_miss if row["refuted"]
                                  else section.hyperparameters)
            t_fit = time.perf_counter() - t1
            zones = _still_refuted(refuted, models, tol)
            pareto, optimum = optimize(models, ctx.config.optimize, ctx, start=pareto[list(DESIGN_VARIABLES)]
                                       .to_numpy(float), n_gen=section.n_gen, exclude=_exclusion(zones),
                                       max_stop_probability=section.proposal_stop_probability)
            t_opt = time.perf_counter() - t1 - t_fit
        row.update(status=status or "continue", simulate_time_s=round(t_sim, 3),
                   refit_time_s=round(t_fit, 3), optimize_time_s=round(t_opt, 3),
                   time_s=round(time.perf_counter() - t0, 3))
        history.append(row)
        if status is not None:
            break
    check = front_check(models, pareto, data, next_id, len(history) + 1, section, ctx, full_model, ref,
                        section.max_designs - added)
    infill.append(check)
    data = pd.concat([data, check.drop(columns=["round", "reason"])], ignore_index=True)
    infill = pd.concat(infill, ignore_index=True)
    history = pd.DataFrame(history, columns=HISTORY_COLUMNS)
    summary = {"status": status, "reason": reason, "rounds": len(history), "designs_added": int(added),
               "front_check_designs": int((check["reason"] == "front_check").sum()),
               "final_designs": int(check["reason"].str.startswith("final").sum()), "refuted": [
                   {"sample_id": r["sample_id"], "round": r["round"], "reason": r["reason"],
                    "zone_radius": r["radius"]} for r in refuted],
               "hypervolume_initial": hv0,
               "hypervolume_final": _front_hv(data, ref), "reference_point": dict(zip(OBJ, map(float, ref))),
               "reference_rule": rule}
    record = _record(optimum, infill, history, summary, data, responses, models, pareto, ctx)
    return infill, history, models, pareto, record


def front_check(models, pareto, data, first_id, round_no, section, ctx, full_model, ref, budget):
    """The final front's ``verify.front_points`` points spread along it (the designs the verify stage checks;
    ``reason`` ``front_check``) and up to ``refine.final_designs`` (within ``budget``) front designs by the
    hypervolume gain of the final metamodels' bound, then, where they see no gain left, designs on the
    predicted regime boundary next to the verified front (``final``); those not simulated yet, simulated
    with ``round`` = ``round_no``."""
    vsec = ctx.config.verify
    batch = _Batch(_unit(data[list(DESIGN_VARIABLES)].to_numpy(float), ctx), ctx)
    if vsec.verify_front and len(pareto):
        for x in pareto[list(DESIGN_VARIABLES)].to_numpy(float)[front_rows(pareto, vsec.front_points)]:
            batch.add(x, "front_check")
    k = min(section.final_designs, max(budget, 0))
    if k > 0 and len(pareto):
        rows = verified_front(data, OBJ, DESIGN_VARIABLES)
        cand = _candidates(models, pareto, data[list(DESIGN_VARIABLES)].to_numpy(float)[rows], section, ctx, None,
                           (round_no, 3))
        n0 = len(batch.X)
        _front_picks(batch, cand, data[list(OBJ)].to_numpy(float)[rows], ref, k, label="final", spread=False)
        clf = regime_classifier(models)
        left = k - (len(batch.X) - n0)
        if clf is not None and left > 0:  # where the metamodels see no gain left: the regime boundary of the front
            B = boundary_candidates(clf, data[list(DESIGN_VARIABLES)].to_numpy(float)[rows], left, batch.taken(),
                                    section, ctx, round_no)
            for x, p in zip(B, np.asarray(clf.predict_proba_regime(B), float).reshape(-1) if len(B) else []):
                batch.add(x, f"final: boundary of the verified front, predicted stop probability {p:.2f}")
    X = batch.designs()
    if not len(X):
        return data.iloc[:0].assign(round=np.int64(round_no), reason="")
    return full_model(X, batch.reasons, first_id, round_no)


# --------------------------------------------------------------------------- the recommendation

def _origins(data, infill):
    """Per row of ``data``: where its design came from (``sample``, or ``round k: <reason>``)."""
    by_id = {int(s): f"round {int(r)}: {why}" for s, r, why in zip(infill["sample_id"], infill["round"],
                                                                     infill["reason"])}
    return [by_id.get(int(s), "sample") for s in data["sample_id"]]


def _design_record(row):
    return {v: (int(row[v]) if v in INTEGER_VARIABLES else float(row[v])) for v in DESIGN_VARIABLES}


def recommend(data, infill, models, ctx):
    """The selection rule on the verified front of ``data`` and the decision set around its choice.

    Returns
    -------
    dict or None
        The ``optimum.json`` fields of the recommendation (None when no design
        is feasible on the full model).
    """
    osec = ctx.config.optimize
    rows = verified_front(data, OBJ, DESIGN_VARIABLES)
    if not len(rows):
        return None
    front = data.iloc[rows].reset_index(drop=True)
    origin = np.asarray(_origins(front, infill), dtype=object)
    F = front[list(OBJ)].to_numpy(float)
    i, details = make_scalarization(osec, F).choose(F)
    close = decision_set(F, i, osec.decision_share)
    best = front.iloc[i]
    X = best[list(DESIGN_VARIABLES)].to_numpy(float)[None, :]
    pred = {f"{r.name}_pred": float(np.asarray(models[r.name].predict(X), float).reshape(-1)[0])
            for r in RESPONSES if r.name in models}
    span = np.ptp(F, axis=0)
    return {
        "design": _design_record(best), "L2": float(best["L2"]),
        **{name: float(best[name]) for name in (*OBJ, "max_rms")}, "feasible": True, **pred,
        "selection": osec.selection, "selection_details": {**details, "front_index": int(i)},
        "recommendation": {
            "basis": (f"optimize.selection = {osec.selection!r} on the verified front: the {len(front)} non-dominated "
                      f"feasible designs among the {len(data)} the run simulated on the full model (samples, infill, "
                      "front check); its f1, f2 and max_rms are full-model values, the *_pred ones the final "
                      "metamodels' at it (which have seen it)"),
            "sample_id": int(best["sample_id"]), "origin": str(origin[i]), "n_front": int(len(front)),
            "decision_share": float(osec.decision_share),
            "decision_range": {o: float(osec.decision_share * s) for o, s in zip(OBJ, span)},
            "decision_set": [{"sample_id": int(front.at[j, "sample_id"]), "origin": str(origin[j]),
                              "design": _design_record(front.iloc[j]),
                              **{o: float(front.at[j, o]) for o in OBJ}, "chosen": bool(j == i)} for j in close],
            "decision_note": (f"{len(close)} design(s) of the verified front lie within "
                              f"{osec.decision_share:.0%} of the front's range of the recommendation in every "
                              "objective" + (": the choice is firm" if len(close) == 1 else
                                             ": any of them is as good a choice by the rule's measure")),
        },
    }


def _proposal_record(optimum, infill, history):
    """The metamodels' last proposal (the optimize record) with its verification by the round that simulated it."""
    out = dict(optimum)
    last = history.iloc[-1] if len(history) else None
    if last is not None and np.isfinite(last[f"rel_error_{OBJ[0]}"]):
        k = int(last["round"])
        row = infill.loc[infill["round"] == k].iloc[0]
        out["verified"] = {
            "round": k, **{o: float(row[o]) for o in (*OBJ, "max_rms")}, "feasible": bool(row["feasible"]),
            "sample_id": int(row["sample_id"]), **{f"rel_error_{o}": float(last[f"rel_error_{o}"]) for o in OBJ},
            "prediction": (f"{', '.join(f'{o}_pred' for o in OBJ)} were predicted before this design was simulated, "
                           f"by the metamodels of round {k - 1}" + (" (the fit stage's)" if k == 1 else ""))}
    else:
        out["verified"] = None
        out["note"] = ("no refine round simulated this proposal fresh (refine off, or it had been simulated before): "
                       "the verify stage checks it")
    return out


def count_designs(data, n_samples, record, pareto, ctx):
    """Distinct designs the pipeline simulates: samples, infill (the front check included) and those verify adds.

    verify simulates the recommendation, the proposal, the baseline, the
    paper's optimum and, with ``verify.verify_front``, ``verify.front_points``
    front points (:func:`pipeline.stages.optimize.front_rows`); those not
    simulated already count.
    """
    vsec = ctx.config.verify
    X = [[float(d[v]) for v in DESIGN_VARIABLES]
         for d in (record["design"], record["proposal"]["design"], BASELINE_DESIGN, PAPER_OPTIMUM_DESIGN)]
    if vsec.verify_front and len(pareto):
        X += pareto[list(DESIGN_VARIABLES)].to_numpy(float)[front_rows(pareto, vsec.front_points)].tolist()
    batch = _Batch(_unit(data[list(DESIGN_VARIABLES)].to_numpy(float), ctx), ctx)
    verified_new = sum(batch.add(x, "verify") for x in X)
    return {"samples": int(n_samples), "infill": int(len(data) - n_samples), "verify_new": int(verified_new),
            "total_distinct": int(len(data) + verified_new),
            "note": "distinct designs run on the full model: samples + infill (the front check included) + those "
                    "verify adds (the baseline and the paper's optimum, unless simulated before)"}


def _record(optimum, infill, history, summary, data, responses, models, pareto, ctx):
    """``optimum.json``: the recommendation, the metamodels' last proposal beside it, refine's summary."""
    proposal = _proposal_record(optimum, infill, history)
    rec = recommend(data, infill, models, ctx)
    if rec is None:  # nothing feasible on the full model: the proposal is all there is, and it says so
        rec = {k: optimum.get(k) for k in ("design", "L2", *(f"{r.name}_pred" for r in RESPONSES))}
        rec.update(selection=optimum.get("selection"), feasible=False, recommendation={
            "basis": "no design the run simulated is feasible on the full model: the metamodels' last proposal "
                     "stands in, unverified by any feasible design", "decision_set": []})
    out = {**rec, "proposal": proposal}
    summary["designs"] = count_designs(data, len(responses), out, pareto, ctx)
    out["refine"] = summary
    return jsonable(out)


def run(inputs, section, ctx, round_stores):
    """Stage adapter (:mod:`pipeline.graph`): ``responses.parquet``, ``metamodels_initial``,
    ``pareto_initial.csv``, ``optimum_initial.json`` -> ``infill.parquet``, ``refine_history.csv``,
    ``metamodels``, ``pareto.csv``, ``optimum.json``."""
    models = inputs["metamodels_initial"]
    if not isinstance(models, Metamodels):
        models = Metamodels(models, {r: {"model": getattr(m, "name", type(m).__name__), "refit": "fit stage"}
                                     for r, m in models.items()})
    def full_model(X, reasons, first_id, round_no):
        return simulate_round(X, reasons, first_id, round_no, section, ctx, round_stores)

    infill, history, models, pareto, optimum = refine(
        inputs["responses.parquet"], models, inputs["pareto_initial.csv"], inputs["optimum_initial.json"],
        section, ctx, full_model)
    return {"infill.parquet": infill, "refine_history.csv": history, "metamodels": models,
            "pareto.csv": pareto, "optimum.json": optimum}
