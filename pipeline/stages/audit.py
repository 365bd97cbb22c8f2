"""Stage (on demand, not in ``make all``): NSGA-II on the full model, the yardstick of the surrogate pipeline.

The optimize stage's NSGA-II (:func:`~pipeline.stages.optimize.run_nsga2`:
the same pymoo problem, integer repair and scaled constraints, built by
:class:`~pipeline.stages.optimize.SurrogateStudy`) with the full model in
place of the metamodels: :class:`FullModel` serves ``predict`` by running
each population through the simulate stage's parallel batches
(:func:`~pipeline.stages.simulate.simulate`). Its own budget (``audit``
section, default population 40 x 25 generations = 1,000 designs).

Resumable: every batch of every generation is checkpointed in the stage's
:class:`~pipeline.checkpoints.BatchStore` (batch ids run on over the
generations). The search is seeded and replays identically, so a rerun after
``kill -9`` proposes the same populations, loads the batches already done
and simulates only the missing ones; the result equals an uninterrupted run.
A stored batch whose designs differ from the replayed ones (another pymoo,
say) is simulated again and overwritten.

Outputs: ``audit_front.csv``, the non-dominated feasible designs among ALL
designs the audit evaluated (full-model values), and ``audit.json``
(budget, designs and simulations used, wall time, hypervolume and its
reference point, the front's knee point, best f1 and f2).

The comparison with the surrogate pipeline (:func:`pipeline.moo.pipeline_designs`,
:func:`pipeline.moo.verified_front`, :func:`pipeline.moo.hypervolume`, :func:`pipeline.moo.compare_fronts`) is
pure and is drawn by the report. Reference point of every hypervolume: the ``audit``
section's rule (:func:`reference_point`), by default ``reference_factor`` 1.1 x the baseline design's
full-model (f1, f2) (the baseline of Table A1; the audit simulates it
itself, the same numbers the verify stage reports for it), or an explicit
``reference_point``.
"""
from __future__ import annotations

import math
import time

import numpy as np
import pandas as pd

from ..jsonable import jsonable
from ..model.parameters import DESIGN_VARIABLES, INTEGER_VARIABLES
from ..model.study import DESIGN_COLUMNS, OBJECTIVES
from ..moo import Scalarization, hypervolume, reference_from, verified_front
from .optimize import RMS_RESPONSE, SurrogateStudy, run_nsga2
from .simulate import baseline_objectives, simulate

OBJ = tuple(o.name for o in OBJECTIVES)
#: Full-model responses NSGA-II reads (objectives and the RMS constraint).
SERVED = (*OBJ, RMS_RESPONSE)
#: Columns of ``audit_front.csv``.
FRONT_COLUMNS = ["eval_id", "generation", *DESIGN_VARIABLES, "L2", *OBJ, RMS_RESPONSE, "feasible"]


# --------------------------------------------------------------------------- the full model as "metamodels"

class _Window:
    """The batches ``offset .. offset + n - 1`` of a store, seen as batches ``0 .. n - 1`` (one generation).

    ``trust=False`` reports no batch done, so every batch is simulated again (and overwritten).
    """

    def __init__(self, store, offset, n, trust=True):
        self.store, self.offset, self.n, self.trust = store, offset, n, trust

    def done(self):
        if not self.trust:
            return set()
        return {b - self.offset for b in self.store.done() if self.offset <= b < self.offset + self.n}

    def save(self, b, sims, resp):
        self.store.save(self.offset + b, sims, resp)

    def load(self, batch_ids):
        sims, resp, damaged = self.store.load([self.offset + b for b in batch_ids])
        return sims, resp, [b - self.offset for b in damaged]

    def set_aside(self, b):
        return self.store.set_aside(self.offset + b)


def _integer_rounded(X):
    X = np.array(X, dtype=float, copy=True)
    for name in INTEGER_VARIABLES:
        j = DESIGN_VARIABLES.index(name)
        X[:, j] = np.round(X[:, j])
    return X


class FullModel:
    """The full model behind the metamodel interface: ``models()[name].predict(X)`` for f1, f2, max_rms.

    Each new population X is simulated once (the three responses share it),
    in batches of ``section.batch_size`` designs on ``section.n_jobs``
    workers, checkpointed in ``store``.

    Parameters
    ----------
    ctx : ModelContext
    section : AuditSection
    store : BatchStore
        ``done()``, ``save(batch_id, sims, responses)``, ``load(batch_ids)``.
    """

    def __init__(self, ctx, section, store):
        self.ctx, self.store = ctx, store
        self.sim_section = ctx.config.simulate.model_copy(
            update={"n_jobs": section.n_jobs, "batch_size": section.batch_size, "progress": False})
        self.frames = []  # responses of each evaluated population, in order
        self.next_id = self.next_batch = 0
        self.batches = {"total": 0, "loaded": 0, "computed": 0, "replaced": 0}
        self._last = None  # (X bytes, responses) of the latest population

    def evaluate(self, X):
        """Full-model responses of designs X, shape (k, 5): a DataFrame of the simulate stage's columns."""
        X = np.ascontiguousarray(X, dtype=float)
        key = X.tobytes()
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        k, bs = len(X), self.sim_section.batch_size
        samples = pd.DataFrame(X, columns=list(DESIGN_VARIABLES))
        samples.insert(0, "sample_id", np.arange(self.next_id, self.next_id + k, dtype=np.int64))
        n_batches = math.ceil(k / bs)
        window = _Window(self.store, self.next_batch, n_batches)
        loaded = len(window.done())
        _, resp = simulate(samples, self.sim_section, self.ctx, window)
        if not np.array_equal(resp[list(DESIGN_VARIABLES)].to_numpy(float), _integer_rounded(X)):
            self.batches["replaced"] += loaded  # checkpoints of another search: simulate this population anew
            _, resp = simulate(samples, self.sim_section, self.ctx, _Window(self.store, self.next_batch, n_batches,
                                                                          trust=False))
            loaded = 0
        resp.insert(1, "generation", np.int64(len(self.frames)))
        self.batches.update(total=self.batches["total"] + n_batches, loaded=self.batches["loaded"] + loaded,
                            computed=self.batches["computed"] + n_batches - loaded)
        self.frames.append(resp)
        self.next_id += k
        self.next_batch += n_batches
        self._last = (key, resp)
        return resp

    def models(self):
        """Response name -> object with ``predict(X) -> ndarray (k,)`` (what SurrogateStudy needs)."""
        return {name: _Served(self, name) for name in SERVED}

    def history(self):
        """Every evaluated design in order: ``eval_id`` (= sample_id), ``generation``, the responses' columns."""
        if not self.frames:
            return pd.DataFrame(columns=["eval_id", "generation", *DESIGN_COLUMNS])
        return pd.concat(self.frames, ignore_index=True).rename(columns={"sample_id": "eval_id"})


class _Served:
    def __init__(self, full, name):
        self.full, self.name = full, name

    def predict(self, X):
        return self.full.evaluate(X)[self.name].to_numpy(float)


# --------------------------------------------------------------------------- the reference point

def reference_point(section, ctx):
    """The hypervolume's reference point, its rule and the baseline's full-model objectives (None when explicit),
    by :func:`pipeline.moo.reference_from` (one rule for refine, the audit and the report).

    Returns
    -------
    (ndarray (n_obj,), str, dict or None)
    """
    ref, rule, F = reference_from(section, lambda: baseline_objectives(ctx))
    return ref, rule, None if F is None else dict(zip(OBJ, map(float, F)))


# --------------------------------------------------------------------------- the stage

def _point(row):
    """A front row as a JSON record: design, L2, objectives, max_rms, eval_id."""
    design = {k: (int(row[k]) if k in INTEGER_VARIABLES else float(row[k])) for k in DESIGN_VARIABLES}
    return jsonable({"design": design, "eval_id": int(row["eval_id"]), "L2": float(row["L2"]),
                     **{k: float(row[k]) for k in (*OBJ, RMS_RESPONSE)}})


def audit(section, ctx, store):
    """NSGA-II on the full model; returns ``(front, record)`` (module docstring).

    Parameters
    ----------
    section : AuditSection
        ``pop_size``, ``n_gen``, ``seed``, ``n_jobs``, ``batch_size``,
        ``reference_factor``, ``reference_point``.
    ctx : ModelContext
    store : BatchStore
        The stage's checkpoints.

    Returns
    -------
    front : DataFrame
        :data:`FRONT_COLUMNS`, sorted by f1.
    record : dict
        JSON-able: what ``audit.json`` holds.
    """
    t0 = time.perf_counter()
    full = FullModel(ctx, section, store)
    _, _, _, stats = run_nsga2(SurrogateStudy(full.models(), ctx), section, ctx.lower, ctx.upper)
    seen = full.history()
    front = seen.iloc[verified_front(seen, OBJ, DESIGN_VARIABLES)][FRONT_COLUMNS].reset_index(drop=True)
    ref, rule, baseline = reference_point(section, ctx)
    n_cond = len(ctx.study.conditions)
    record = {
        "budget": {"pop_size": section.pop_size, "n_gen": section.n_gen, "seed": section.seed,
                   "planned_designs": section.pop_size * section.n_gen},
        "evaluations": int(len(seen)), "designs": int(len(seen[list(DESIGN_VARIABLES)].drop_duplicates())),
        "simulations": int(len(seen) * n_cond), "n_conditions": n_cond,
        "reference_simulations": 0 if baseline is None else n_cond,
        "n_failed": int((seen["status"] != "ok").sum()), "n_feasible": int(seen["feasible"].astype(bool).sum()),
        "n_front": int(len(front)), "batches": full.batches, "nsga2": stats,
        "hypervolume": hypervolume(front[list(OBJ)].to_numpy(float), ref),
        "reference_point": dict(zip(OBJ, map(float, ref))), "reference_rule": rule, "baseline": baseline,
        "knee": None, "best_f1": None, "best_f2": None,
    }
    if len(front):
        F = front[list(OBJ)].to_numpy(float)
        i, details = Scalarization("knee", F, names=OBJ).choose(F)
        record.update(knee={**_point(front.iloc[i]), "definition": details["definition"]},
                      best_f1=_point(front.iloc[int(np.argmin(F[:, 0]))]),
                      best_f2=_point(front.iloc[int(np.argmin(F[:, 1]))]))
    record["wall_time_s"] = round(time.perf_counter() - t0, 3)
    return front, jsonable(record)


def run(inputs, section, ctx, store):
    """Stage adapter (:mod:`pipeline.graph`): no inputs -> ``audit_front.csv``, ``audit.json``."""
    front, record = audit(section, ctx, store)
    return {"audit_front.csv": front, "audit.json": record}
