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
front (those not simulated yet: the points the verify stage checks) with the
``final`` designs (what is left of ``max_designs`` after the rounds, less
``anchor_designs`` and ``gap_designs``, up to ``final_designs``: front designs by the final
metamodels' hypervolume gain, then the regime boundary). Last, the
``anchor`` designs (up to ``anchor_designs``, within ``max_designs``): a
compass search on the full model itself (:class:`pipeline.moo.walk.
ExtremeWalk`, :func:`pipeline.stages.refine_walk.walk_extremes`) from the
verified front's extreme in each objective and from its knee (the selection
rule's choice), each walker stepping along the coordinates (one level of an
integer variable) and keeping a step when its full-model objectives add
hypervolume to the verified front: the front's tails are where the
metamodels are least trustworthy (a corner the sample hardly saw; a regime
boundary the front runs along, where the best designs sit just short of it),
so the picks by prediction stop short there. Then the ``gap`` designs (what
the walk leaves of ``max_designs``, up to ``gap_designs``): the designs halfway
across the largest gaps between neighbours of the verified front, halfway in
the model's inputs (:mod:`pipeline.moo.gaps`,
:func:`pipeline.stages.refine_gaps.fill_gaps`): the walk stretches the
front's ends, the gaps fill what lies between. The **recommendation** is the
selection rule (``optimize.selection``) applied to the verified front of
every design the run simulated (samples, infill, front check, final, anchor
and gap designs), with the **decision set**: the verified-front designs within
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

from ..evaluation import baseline_objectives, simulate
from ..moo import hypervolume, reference_from, verified_front
from ..moo.infill import zone_radius
from ..moo.optimum import optimize
from ..problem import objective_names
from ..surrogates.fitting import Metamodels, refit
from .refine_after import after_rounds
from .refine_plan import _unit, plan_round
from .refine_record import _record

#: Designs per worker call of the round's simulations (a round is small: one or two designs per call).
INFILL_CHUNK = 2
#: Why a design was added (``infill.parquet`` ``reason``), in the order a round plans them.
REASONS = ("proposal", "miss", "boundary", "front", "front_check", "final", "anchor", "gap")



def history_columns(names):
    """Columns of ``refine_history.csv`` for the objectives ``names``."""
    return ["round", "designs_added", *(f"added_{r}" for r in REASONS[:4]), "designs_simulated",
            *(c for o in names for c in (f"{o}_pred", f"{o}_full", f"rel_error_{o}")), "within_tolerance",
            "refuted", "refuted_front", "refuted_total", "hypervolume", "hv_rel_change", "status", "added",
            "simulate_time_s", "refit_time_s", "optimize_time_s", "time_s"]


def tolerances(section, names):
    """Objective name -> the refine section's relative tolerance (``tol_<name>``; a missing one is an error)."""
    missing = [o for o in names if not hasattr(section, f"tol_{o}")]
    if missing:
        raise ValueError(f"refine has no tolerance for objective(s) {', '.join(missing)} (tol_<name>)")
    return {o: float(getattr(section, f"tol_{o}")) for o in names}


# --------------------------------------------------------------------------- full model, metamodels

def simulate_round(X, reasons, first_id, round_no, section, problem, stores):
    """Full-model responses of the round's designs (sample ids from ``first_id``, ``reason`` per row), resumable.

    The round's store is keyed by a digest of its designs, so a rerun that
    plans the same designs resumes its finished batches.
    """
    samples = problem.space.frame(X)
    samples.insert(0, "sample_id", np.arange(first_id, first_id + len(X), dtype=np.int64))
    plan = hashlib.sha256(np.ascontiguousarray(X, dtype=float).tobytes()).hexdigest()[:16]
    store = stores.round(round_no, plan, INFILL_CHUNK)
    sim_section = problem.config.simulate.model_copy(update={"n_jobs": section.n_jobs, "batch_size": INFILL_CHUNK,
                                                         "progress": False})
    _, resp = simulate(samples, sim_section, problem, store)
    resp["round"] = np.int64(round_no)
    resp["reason"] = pd.Series(list(reasons), dtype=object).astype(str).to_numpy()
    return resp


def refit_models(models, data, problem, hyperparameters="fixed"):
    """The metamodels of every response refit on ``data`` (the designs simulated so far).

    :func:`pipeline.stages.fit.refit`: each response keeps the kind the fit
    stage selected and the given fit's hyperparameters (``"fixed"``, the
    default ``refine.hyperparameters``: ten designs more do not move a
    length scale fitted on hundreds; a round's refit takes ~1 s instead of
    ~12 s) or starts their search from them (``"warm"``), with the fit
    stage's settings (``problem.config.fit``).
    """
    out = refit(models, data, problem.config.fit, problem, hyperparameters=hyperparameters)
    return Metamodels(out.models, out.selection)


def front_hypervolume(table, ref, problem):
    """The hypervolume of the verified front of ``table`` (full-model values) on reference point ``ref``."""
    names = objective_names(problem)
    return hypervolume(table[list(names)].to_numpy(float)[verified_front(table, names, problem.space.names)], ref)


# --------------------------------------------------------------------------- the rounds

def _verdict(optimum, resp, proposal_is_new, hv, hv_prev, tol):
    """The history fields of a round that judge it: the errors at the proposal and the hypervolume."""
    row = {}
    within = proposal_is_new
    for o in tol:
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


def _planned(k, reasons, first_id):
    """The history's first fields of round ``k``: its designs, counted and listed by reason."""
    return {"round": k, "designs_added": len(reasons),
            **{f"added_{r}": sum(w.split(":")[0] == r for w in reasons) for r in REASONS[:4]},
            "added": _added(reasons, first_id)}


def _added(reasons, first_id):
    """The history's account of a round's designs: per reason, the sample ids it added."""
    parts = []
    for r in REASONS:
        ids = [str(first_id + i) for i, why in enumerate(reasons) if why.split(":")[0] == r]
        if ids:
            parts.append(f"{r} {','.join(ids)}")
    return "; ".join(parts)


def _refuted(X, preds, resp, refuted, round_no, problem, section, tol):
    """The round's designs planned on a prediction (the proposal, the front designs) that the full model
    refuted: an error above the tolerance in some objective. Each gets a zone (:func:`zone_radius`)."""
    out = []
    for i, pred in enumerate(preds):
        if pred is None or resp["status"].iloc[i] != "ok":
            continue
        full = resp[list(tol)].iloc[i].to_numpy(float)
        if np.all(np.abs(np.asarray(pred, float) - full) <= np.array(list(tol.values())) * np.abs(full)):
            continue
        u = _unit(X[i], problem)[0]
        out.append({"design": X[i], "U": u, "sample_id": int(resp["sample_id"].iloc[i]), "round": round_no,
                    "reason": resp["reason"].iloc[i].split(":")[0], "full": dict(zip(tol, map(float, full))),
                    "radius": zone_radius(u, [r["U"] for r in refuted + out], section.refuted_radius)})
    return out


def _still_refuted(refuted, models, tol):
    """The refuted designs the refitted metamodels still mispredict (beyond a tolerance) at the refuted
    design itself: their zones stay closed; where the metamodels have learned the value, the zone opens."""
    if not refuted:
        return []
    X = np.array([r["design"] for r in refuted], float)
    wrong = np.zeros(len(refuted), bool)
    for o in tol:
        pred = np.asarray(models[o].predict(X), float).reshape(-1)
        full = np.array([r["full"][o] for r in refuted], float)
        wrong |= ~(np.abs(pred - full) <= tol[o] * np.abs(full))
    return [r for r, w in zip(refuted, wrong) if w]


def _exclusion(zones, d):
    return (np.array([z["U"] for z in zones]).reshape(-1, d),
            np.array([z["radius"] for z in zones], float))


def _reoptimise(models, data, pareto, refuted, missed, section, problem, tol):
    """Refit on ``data``, then NSGA-II and the polish from the last front, outside the zones still refuted and
    with the proposal's margin from the regime boundary: (models, pareto, optimum, the zones' exclusion,
    refit s, optimize s); the next round plans outside the same zones.

    After a miss the hyperparameters (and the classifier's form) fitted where the regime was unseen are
    searched again from the current ones: the metamodels learn from it, not only from its data.
    """
    t0 = time.perf_counter()
    models = refit_models(models, data, problem, section.hyperparameters_after_miss if missed else section.hyperparameters)
    t_fit = time.perf_counter() - t0
    exclude = _exclusion(_still_refuted(refuted, models, tol), len(problem.space))
    pareto, optimum = optimize(models, problem.config.optimize, problem, start=problem.space.array(pareto),
                               n_gen=section.n_gen, exclude=exclude,
                               max_stop_probability=section.proposal_stop_probability)
    return models, pareto, optimum, exclude, t_fit, time.perf_counter() - t0 - t_fit


def refine(responses, models, pareto, optimum, section, problem, full_model):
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
    problem : Problem
        ``problem.config.fit`` and ``problem.config.optimize`` drive the refits and
        reoptimisations, ``problem.config.audit`` the hypervolume's reference point.
    full_model : callable
        ``full_model(X, reasons, first_id, round_no) -> DataFrame``: the
        full-model responses of designs X (the responses' columns, ``round``
        and ``reason``); the stage passes :func:`simulate_round` on its
        checkpoint stores.

    Returns
    -------
    infill, history, models, pareto, optimum
        ``infill``: the added designs (the responses' columns + ``round`` and
        ``reason``); ``history``: :func:`history_columns`, one row per round;
        the final metamodels, front and the ``optimum.json`` record
        (:func:`_record`).
    """
    names = objective_names(problem)
    tol = tolerances(section, names)
    ref, rule, _ = reference_from(problem.config.audit, lambda: baseline_objectives(problem))
    data = responses.copy()
    hv_prev = hv0 = front_hypervolume(data, ref, problem)
    next_id = int(responses["sample_id"].max()) + 1 if len(responses) else 0
    infill, history, refuted, misses, exclude = [], [], [], [], _exclusion([], len(problem.space))
    status, reason, added = "off", "refine.max_rounds = 0: the rounds are off (the proposal is the initial one)", 0
    for k in range(1, section.max_rounds + 1):
        t0 = time.perf_counter()
        m = min(section.batch_size, section.max_designs - added)
        X, why, preds, proposal_is_new = plan_round(models, pareto, optimum, data, misses, m, section, problem, k,
                                                    ref, exclude=exclude)
        resp = full_model(X, why, next_id, k) if len(X) else data.iloc[:0].assign(round=np.int64(k), reason="")
        t_sim = time.perf_counter() - t0
        row = _planned(k, why, next_id)
        next_id += len(X)
        added += len(X)
        infill.append(resp)
        data = pd.concat([data, resp.drop(columns=["round", "reason"])], ignore_index=True)
        hv = front_hypervolume(data, ref, problem)
        row.update(designs_simulated=len(data), **_verdict(optimum, resp, proposal_is_new, hv, hv_prev, tol))
        new_refuted = _refuted(X, preds, resp, refuted, k, problem, section, tol)
        misses = [r for r in new_refuted if r["reason"] == "proposal"]  # their neighbourhoods: next round's
        refuted += new_refuted
        row["refuted_front"] = sum(r["reason"] != "proposal" for r in new_refuted)
        row["refuted_total"] = len(refuted)
        hv_prev = hv
        t_fit = t_opt = 0.0
        status, reason = _stopping(row, added, section, tol)
        if status is None:
            models, pareto, optimum, exclude, t_fit, t_opt = _reoptimise(models, data, pareto, refuted, row["refuted"],
                                                                section, problem, tol)
        row.update(status=status or "continue", simulate_time_s=round(t_sim, 3),
                   refit_time_s=round(t_fit, 3), optimize_time_s=round(t_opt, 3),
                   time_s=round(time.perf_counter() - t0, 3))
        history.append(row)
        if status is not None:
            break
    data, infill, extra = after_rounds(models, pareto, data, infill, next_id, len(history) + 1, added, section,
                                        problem, full_model, ref)
    infill = pd.concat(infill, ignore_index=True)
    history = pd.DataFrame(history, columns=history_columns(names))
    summary = {"status": status, "reason": reason, "rounds": len(history), "designs_added": int(added), **extra,
               "refuted": [{k: r[k] for k in ("sample_id", "round", "reason")} | {"zone_radius": r["radius"]}
                           for r in refuted],
               "hypervolume_initial": hv0, "hypervolume_final": front_hypervolume(data, ref, problem),
               "reference_point": dict(zip(names, map(float, ref))), "reference_rule": rule}
    record = _record(optimum, infill, history, summary, data, responses, models, pareto, problem)
    return infill, history, models, pareto, record


def run(inputs, section, problem, round_stores):
    """Stage adapter (:mod:`pipeline.graph`): ``responses.parquet``, ``metamodels_initial``,
    ``pareto_initial.csv``, ``optimum_initial.json`` -> ``infill.parquet``, ``refine_history.csv``,
    ``metamodels``, ``pareto.csv``, ``optimum.json``."""
    models = inputs["metamodels_initial"]
    if not isinstance(models, Metamodels):
        models = Metamodels(models, {r: {"model": getattr(m, "name", type(m).__name__), "refit": "fit stage"}
                                     for r, m in models.items()})
    def full_model(X, reasons, first_id, round_no):
        return simulate_round(X, reasons, first_id, round_no, section, problem, round_stores)

    infill, history, models, pareto, optimum = refine(
        inputs["responses.parquet"], models, inputs["pareto_initial.csv"], inputs["optimum_initial.json"],
        section, problem, full_model)
    return {"infill.parquet": infill, "refine_history.csv": history, "metamodels": models,
            "pareto.csv": pareto, "optimum.json": optimum}
