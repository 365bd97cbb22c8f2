"""Stage 6b: adaptive infill between optimize and verify (issue 9).

A metamodel fitted on a space-filling sample is least trustworthy where the
optimizer takes it: at the edge of the front it predicts. Each round, as
surrogate-assisted optimizers do (SSA-NSGA-II, EGO, Dakota's surrogate-based
optimization):

1. a batch of ``batch_size`` designs: the chosen point (the current
   optimum) first, then points of the current predicted front spread evenly
   along it in normalised f1 (:func:`~pipeline.stages.optimize.spread_indices`)
   and, when a metamodel exposes ``predict_proba_regime(X)`` (a regime
   classifier), up to ``boundary_designs`` designs near the front whose
   predicted probability of the stop regime lies in ``uncertain_band``
   (perturbations of the front designs, picked farthest apart). Designs
   already simulated are skipped;
2. the full model on them, in parallel batches of the simulate stage, each
   round checkpointed in a store of its own (a rerun after ``kill -9``
   recomputes only the missing batches and ends with the same result);
3. the verdict of the round: the relative error at the chosen point,
   (prediction - full model) / full model, with the prediction made BEFORE
   the point was simulated (by the metamodels of the previous round), and
   the hypervolume of the verified front (the non-dominated feasible designs
   among every design simulated so far, full-model values, reference point
   :data:`REFERENCE_FACTOR` x the baseline's full-model (f1, f2));
4. unless it stops: the metamodels refit on every design so far (with the
   fit's hyperparameters, ``hyperparameters: fixed``), NSGA-II and the
   polish rerun on them (:func:`~pipeline.stages.optimize.optimize_models`),
   NSGA-II from the last front padded with random designs, ``n_gen``
   generations (a continuation, not a start from scratch).

It stops when both errors are within ``tol_f1``, ``tol_f2`` AND the
hypervolume grew by less than ``hv_share`` in the round (``converged``), or
when ``max_rounds`` rounds or ``max_designs`` infill designs are spent
(``budget``). The final front, optimum and metamodels are those of the last
round: the optimum is the point the last round simulated, reported with its
pre-simulation prediction, and the metamodels are the ones that predicted it
(they have not seen it). ``max_rounds: 0`` turns refine off (final =
initial).
"""
from __future__ import annotations

import hashlib
import time

import numpy as np
import pandas as pd

from ..model.parameters import BASELINE_DESIGN, DESIGN_VARIABLES, INTEGER_VARIABLES, PAPER_OPTIMUM_DESIGN
from ..model.study import OBJECTIVES, crank_length_of, evaluate_designs
from .audit import REFERENCE_FACTOR, hypervolume  # one hypervolume and one reference rule for refine and audit
from .fit import Metamodels, refit
from .optimize import front_rows, non_dominated, optimize_models, spread_indices
from .simulate import simulate, study_frames

#: Designs per worker call of the round's simulations (a round is small: one or two designs per call).
INFILL_CHUNK = 2
#: Two designs closer than this (max over the variables, in bound-widths) are the same design.
SAME_DESIGN_TOL = 1e-9
#: Perturbations of each front design searched for regime-boundary designs, and their step [bound-widths].
BOUNDARY_PERTURBATIONS = 32
BOUNDARY_STEP = 0.05

OBJ = tuple(o.name for o in OBJECTIVES)
HISTORY_COLUMNS = ["round", "designs_added", "boundary_designs", "designs_simulated",
                   *(c for o in OBJ for c in (f"{o}_pred", f"{o}_full", f"rel_error_{o}")), "within_tolerance",
                   "hypervolume", "hv_rel_change", "status", "simulate_time_s", "refit_time_s",
                   "optimize_time_s", "time_s"]


# --------------------------------------------------------------------------- designs

def _unit(X, ctx):
    return (np.atleast_2d(np.asarray(X, float)) - ctx.lower) / (ctx.upper - ctx.lower)


def _is_new(U, known_U):
    """Per row of U: no row of known_U within :data:`SAME_DESIGN_TOL`."""
    if not len(known_U):
        return np.ones(len(U), bool)
    d = np.abs(U[:, None, :] - known_U[None, :, :]).max(axis=2)
    return d.min(axis=1) > SAME_DESIGN_TOL


def regime_classifier(models):
    """The first metamodel (f1 first) that predicts the probability of the stop regime, or None."""
    for name in (*OBJ, *models):
        if name in models and callable(getattr(models[name], "predict_proba_regime", None)):
            return models[name]
    return None


def boundary_candidates(model, X_front, k, known_U, section, ctx, round_no):
    """Up to ``k`` designs near the front whose stop-regime probability is in ``section.uncertain_band``.

    Perturbations (:data:`BOUNDARY_PERTURBATIONS` per front design, normal
    steps of :data:`BOUNDARY_STEP` bound-widths in the continuous variables,
    n kept) with L2 within its limits; the first is the most uncertain (p
    nearest 0.5), each next one the farthest from those already picked and
    from ``known_U`` (scaled designs already simulated or planned).
    """
    if k <= 0 or not len(X_front):
        return np.empty((0, len(DESIGN_VARIABLES)))
    rng = np.random.default_rng([section.seed, round_no])
    cont = np.array([v not in INTEGER_VARIABLES for v in DESIGN_VARIABLES])
    U0 = np.repeat(_unit(X_front, ctx), BOUNDARY_PERTURBATIONS, axis=0)
    U = np.clip(U0 + cont * rng.normal(0.0, BOUNDARY_STEP, U0.shape), 0.0, 1.0)
    X = ctx.lower + U * (ctx.upper - ctx.lower)
    p = np.asarray(model.predict_proba_regime(X), float).reshape(-1)
    L2 = crank_length_of(X, ctx.params)
    lo, hi = section.uncertain_band
    with np.errstate(invalid="ignore"):
        ok = (p >= lo) & (p <= hi) & (L2 >= ctx.study.L2_min) & (L2 <= ctx.study.L2_max) & _is_new(U, known_U)
    U, p = U[ok], p[ok]
    picked = []
    while len(picked) < k and len(U):
        if not picked:
            j = int(np.argmin(np.abs(p - 0.5)))
        else:
            ref = np.vstack([known_U, U[picked]]) if len(known_U) else U[picked]
            d = np.abs(U[:, None, :] - ref[None, :, :]).max(axis=2).min(axis=1)
            if d.max() <= SAME_DESIGN_TOL:
                break
            j = int(np.argmax(d))
        picked.append(j)
    return ctx.lower + U[picked] * (ctx.upper - ctx.lower)


class _Batch:
    """Designs planned for a round, kept distinct from each other and from the designs already simulated."""

    def __init__(self, known_U, ctx):
        self.known, self.ctx, self.X = known_U, ctx, []

    def taken(self):
        """Scaled designs simulated or planned."""
        return np.vstack([self.known, _unit(self.X, self.ctx)]) if self.X else self.known

    def add(self, x):
        """Plan design ``x`` unless it is simulated or planned already; True when added."""
        if _is_new(_unit(x, self.ctx), self.taken())[0]:
            self.X.append(np.asarray(x, float))
            return True
        return False


def plan_round(models, pareto, optimum, simulated_X, m, section, ctx, round_no):
    """The round's designs (the chosen point first) and how many are boundary designs.

    Returns
    -------
    X : ndarray, shape (<= m, 5)
        The chosen point (when new), front points, boundary designs.
    n_boundary : int
    chosen_is_new : bool
        False when the chosen point was simulated before (it is then not in X,
        and the round has no fresh prediction to judge).
    """
    batch = _Batch(_unit(simulated_X, ctx), ctx)
    chosen_is_new = batch.add([float(optimum["design"][v]) for v in DESIGN_VARIABLES])
    X_front = pareto[list(DESIGN_VARIABLES)].to_numpy(float)
    clf = regime_classifier(models)
    B = np.empty((0, len(DESIGN_VARIABLES)))
    if clf is not None:
        B = boundary_candidates(clf, X_front, min(section.boundary_designs, m - len(batch.X)), batch.taken(),
                                section, ctx, round_no)
    want = m - len(batch.X) - len(B)
    F = pareto[[f"{o}_pred" for o in OBJ]].to_numpy(float)
    rows = []
    for j in range(max(want, 1), len(F) + 1 if want > 0 else 0):  # widen the spread until enough points are new
        trial = _Batch(batch.taken(), ctx)
        rows = [i for i in spread_indices(F, j) if trial.add(X_front[i])]
        if len(rows) >= want:
            rows = [rows[r] for r in spread_indices(F[rows], want)]
            break
    for i in rows:
        batch.add(X_front[i])
    X = np.vstack([np.array(batch.X).reshape(-1, len(DESIGN_VARIABLES)), B])
    return X, len(B), chosen_is_new


# --------------------------------------------------------------------------- full model, metamodels, front

def simulate_round(X, first_id, round_no, section, ctx, stores):
    """Full-model responses of the round's designs (sample ids from ``first_id``), resumable.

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


def verified_front(table):
    """Rows of ``table`` (full-model responses) on the verified front: feasible, non-dominated (f1, f2)."""
    F = table[list(OBJ)].to_numpy(float)
    ok = np.flatnonzero(table["status"].eq("ok").to_numpy() & table["feasible"].to_numpy(bool)
                        & np.all(np.isfinite(F), axis=1))
    return ok[non_dominated(F[ok])]




def _front_hv(table, ref):
    return hypervolume(table[list(OBJ)].to_numpy(float)[verified_front(table)], ref)


# --------------------------------------------------------------------------- the rounds

def _verdict(optimum, resp, chosen_is_new, hv, hv_prev, section):
    """The history fields of a round that judge it: the errors at the chosen point and the hypervolume."""
    row = {}
    within = chosen_is_new
    for o, tol in zip(OBJ, (section.tol_f1, section.tol_f2)):
        pred = float(optimum[f"{o}_pred"]) if optimum.get(f"{o}_pred") is not None else float("nan")
        full = float(resp[o].iloc[0]) if chosen_is_new else float("nan")
        err = (pred - full) / full if chosen_is_new and full != 0 else float("nan")
        row.update({f"{o}_pred": pred, f"{o}_full": full, f"rel_error_{o}": err})
        within = within and bool(abs(err) <= tol)
    change = (hv - hv_prev) / hv_prev if hv_prev > 0 else (0.0 if hv == hv_prev else float("inf"))
    row.update(within_tolerance=bool(within), hypervolume=hv, hv_rel_change=change)
    return row


def _stopping(row, added, section):
    """(status, reason) after a round: ``converged``, ``budget`` or (None, None) to go on."""
    k = row["round"]
    if row["within_tolerance"] and row["hv_rel_change"] < section.hv_share:
        return "converged", (f"round {k}: errors at the chosen point within tol_f1 = {section.tol_f1:g}, tol_f2 = "
                             f"{section.tol_f2:g} and hypervolume change {row['hv_rel_change']:.2%} < hv_share = "
                             f"{section.hv_share:.2%}")
    if k == section.max_rounds or added >= section.max_designs or not row["designs_added"]:
        spent = (f"max_rounds = {section.max_rounds} rounds" if k == section.max_rounds else
                 f"max_designs = {section.max_designs} infill designs" if row["designs_added"] else
                 "the new designs of the front")
        return "budget", f"round {k}: {spent} spent before the errors and the hypervolume met their tolerances"
    return None, None


def refine(responses, models, pareto, optimum, section, ctx, stores):
    """The infill rounds (module docstring).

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
        reoptimisations, ``ctx.config.simulate.backend`` the simulations.
    stores : RoundStores
        ``round(k, plan, batch_size) -> BatchStore``, the checkpoints of round k.

    Returns
    -------
    infill, history, models, pareto, optimum
        ``infill``: the added designs (the responses' columns + ``round``);
        ``history``: :data:`HISTORY_COLUMNS`, one row per round; the final
        metamodels, front and optimum record (:func:`_final_optimum`).
    """
    ref = REFERENCE_FACTOR * baseline_objectives(ctx)
    data = responses.copy()
    hv_prev = hv0 = _front_hv(data, ref)
    next_id = int(responses["sample_id"].max()) + 1 if len(responses) else 0
    infill, history, status, reason = [], [], "off", "refine.max_rounds = 0: refine is off (final = initial)"
    added = 0
    for k in range(1, section.max_rounds + 1):
        t0 = time.perf_counter()
        m = min(section.batch_size, section.max_designs - added)
        X, n_bound, chosen_is_new = plan_round(models, pareto, optimum, data[list(DESIGN_VARIABLES)].to_numpy(float),
                                               m, section, ctx, k)
        resp = simulate_round(X, next_id, k, section, ctx, stores) if len(X) else data.iloc[:0].assign(round=k)
        t_sim = time.perf_counter() - t0
        next_id += len(X)
        added += len(X)
        infill.append(resp)
        data = pd.concat([data, resp.drop(columns="round")], ignore_index=True)
        hv = _front_hv(data, ref)
        row = {"round": k, "designs_added": len(X), "boundary_designs": n_bound, "designs_simulated": len(data),
               **_verdict(optimum, resp, chosen_is_new, hv, hv_prev, section)}
        hv_prev = hv
        t_fit = t_opt = 0.0
        status, reason = _stopping(row, added, section)
        if status is None:
            t1 = time.perf_counter()
            models = refit_models(models, data, ctx, section.hyperparameters)
            t_fit = time.perf_counter() - t1
            pareto, optimum = optimize_models(models, ctx.config.optimize, ctx,
                                              start=pareto[list(DESIGN_VARIABLES)].to_numpy(float), n_gen=section.n_gen)
            t_opt = time.perf_counter() - t1 - t_fit
        row.update(status=status or "continue", simulate_time_s=round(t_sim, 3),
                   refit_time_s=round(t_fit, 3), optimize_time_s=round(t_opt, 3),
                   time_s=round(time.perf_counter() - t0, 3))
        history.append(row)
        if status is not None:
            break
    infill = (pd.concat(infill, ignore_index=True) if infill else responses.iloc[:0].assign(round=np.int64(0)))
    history = pd.DataFrame(history, columns=HISTORY_COLUMNS)
    summary = {"status": status, "reason": reason, "rounds": len(history), "designs_added": int(added),
               "hypervolume_initial": hv0, "reference_point": dict(zip(OBJ, map(float, ref))),
               "reference_rule": f"{REFERENCE_FACTOR:g} x the baseline's full-model ({', '.join(OBJ)})"}
    return infill, history, models, pareto, _final_optimum(optimum, infill, history, summary, data, pareto, ctx)


def count_designs(data, n_samples, optimum, pareto, ctx):
    """Distinct designs the pipeline simulates: samples, infill and the ones verify adds.

    verify simulates the optimum, the baseline, the paper's optimum and, with
    ``verify.verify_front``, ``verify.front_points`` front points
    (:func:`pipeline.stages.optimize.front_rows`); those not simulated already count.
    """
    vsec = ctx.config.verify
    X = [[float(optimum["design"][v]) for v in DESIGN_VARIABLES],
         *([float(d[v]) for v in DESIGN_VARIABLES] for d in (BASELINE_DESIGN, PAPER_OPTIMUM_DESIGN))]
    if vsec.verify_front and len(pareto):
        X += pareto[list(DESIGN_VARIABLES)].to_numpy(float)[front_rows(pareto, vsec.front_points)].tolist()
    batch = _Batch(_unit(data[list(DESIGN_VARIABLES)].to_numpy(float), ctx), ctx)
    verified_new = sum(batch.add(x) for x in X)
    return {"samples": int(n_samples), "infill": int(len(data) - n_samples), "verify_new": int(verified_new),
            "total_distinct": int(len(data) + verified_new),
            "note": "distinct designs run on the full model: samples + infill + those verify adds (the optimum, "
                    "baseline, paper optimum and verify.front_points front points not simulated before)"}


def _final_optimum(optimum, infill, history, summary, data, pareto, ctx):
    """The optimize record of the final optimum, with its verification by the last round and the summary."""
    out = dict(optimum)
    last = history.iloc[-1] if len(history) else None
    if last is not None and np.isfinite(last[f"rel_error_{OBJ[0]}"]):
        k = int(last["round"])
        row = infill.loc[infill["round"] == k].iloc[0]
        out["verified"] = {
            "round": k, **{o: float(row[o]) for o in (*OBJ, "max_rms")}, "feasible": bool(row["feasible"]),
            **{f"rel_error_{o}": float(last[f"rel_error_{o}"]) for o in OBJ},
            "prediction": (f"{', '.join(f'{o}_pred' for o in OBJ)} were predicted before this design was simulated, "
                           f"by the metamodels of round {k - 1}" + (" (the fit stage's)" if k == 1 else "")
                           + "; those are the final metamodels, which have not seen it")}
    elif last is not None:
        out["verified"] = None
        summary["note"] = "the final chosen point had been simulated before: no fresh prediction to judge it by"
    summary["designs"] = count_designs(data, len(data) - len(infill), optimum, pareto, ctx)
    out["refine"] = summary
    return out


def run(inputs, section, ctx, round_stores):
    """Stage adapter (:mod:`pipeline.graph`): ``responses.parquet``, ``metamodels_initial``,
    ``pareto_initial.csv``, ``optimum_initial.json`` -> ``infill.parquet``, ``refine_history.csv``,
    ``metamodels``, ``pareto.csv``, ``optimum.json``."""
    models = inputs["metamodels_initial"]
    if not isinstance(models, Metamodels):
        models = Metamodels(models, {r: {"model": getattr(m, "name", type(m).__name__), "refit": "fit stage"}
                                     for r, m in models.items()})
    infill, history, models, pareto, optimum = refine(
        inputs["responses.parquet"], models, inputs["pareto_initial.csv"], inputs["optimum_initial.json"],
        section, ctx, round_stores)
    return {"infill.parquet": infill, "refine_history.csv": history, "metamodels": models,
            "pareto.csv": pareto, "optimum.json": optimum}
