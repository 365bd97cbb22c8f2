"""Stage (on demand, not in ``make all``): NSGA-II on the full model, the yardstick of the surrogate pipeline.

The optimize stage's NSGA-II (:func:`~pipeline.moo.nsga.run_nsga2`:
the same pymoo problem, integer repair and scaled constraints, built by
:class:`~pipeline.moo.predicted.SurrogateStudy`) with the full model in
place of the metamodels: :class:`FullModel` serves ``predict`` by running
each population through the simulate stage's parallel batches
(:func:`~pipeline.evaluation.simulate`). Its own budget (``audit``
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

The comparison with the surrogate pipeline (:func:`pipeline.moo.designs.pipeline_designs`,
:func:`pipeline.moo.verified_front`, :func:`pipeline.moo.hypervolume`,
:func:`pipeline.moo.compare_fronts`) is pure and is drawn by the report. Reference point of every hypervolume: the ``audit``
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

from ..evaluation import baseline_objectives, simulate
from ..jsonable import jsonable
from ..moo import Scalarization, hypervolume, reference_from, verified_front
from ..moo.designs import design_columns
from ..moo.nsga import run_nsga2
from ..moo.predicted import SurrogateStudy
from ..problem import modelled_limits, objective_names


def served(problem):
    """Full-model responses NSGA-II reads: the objectives and the limited responses (the ISU's max_rms)."""
    return (*objective_names(problem), *(lim.name for lim in modelled_limits(problem)))


def front_columns(problem):
    """Columns of ``audit_front.csv``."""
    return ["eval_id", "generation", *design_columns(problem)]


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


def _integer_rounded(X, space):
    X = np.array(X, dtype=float, copy=True)
    X[:, space.integer] = np.round(X[:, space.integer])
    return X


class FullModel:
    """The full model behind the metamodel interface: ``models()[name].predict(X)`` for :func:`served`.

    Each new population X is simulated once (the three responses share it),
    in batches of ``section.batch_size`` designs on ``section.n_jobs``
    workers, checkpointed in ``store``.

    Parameters
    ----------
    problem : Problem
    section : AuditSection
    store : BatchStore
        ``done()``, ``save(batch_id, sims, responses)``, ``load(batch_ids)``.
    """

    def __init__(self, problem, section, store):
        self.problem, self.store = problem, store
        self.sim_section = problem.config.simulate.model_copy(
            update={"n_jobs": section.n_jobs, "batch_size": section.batch_size, "progress": False})
        self.frames = []  # responses of each evaluated population, in order
        self.next_id = self.next_batch = 0
        self.batches = {"total": 0, "loaded": 0, "computed": 0, "replaced": 0}
        self._last = None  # (X bytes, responses) of the latest population

    def evaluate(self, X):
        """Full-model responses of designs X, shape (k, d): a DataFrame of the simulate stage's columns."""
        X = np.ascontiguousarray(X, dtype=float)
        key = X.tobytes()
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        k, bs = len(X), self.sim_section.batch_size
        samples = self.problem.space.frame(X)
        samples.insert(0, "sample_id", np.arange(self.next_id, self.next_id + k, dtype=np.int64))
        n_batches = math.ceil(k / bs)
        window = _Window(self.store, self.next_batch, n_batches)
        loaded = len(window.done())
        _, resp = simulate(samples, self.sim_section, self.problem, window)
        if not np.array_equal(self.problem.space.array(resp), _integer_rounded(X, self.problem.space)):
            self.batches["replaced"] += loaded  # checkpoints of another search: simulate this population anew
            _, resp = simulate(samples, self.sim_section, self.problem, _Window(self.store, self.next_batch, n_batches,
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
        return {name: _Served(self, name) for name in served(self.problem)}

    def history(self):
        """Every evaluated design in order: ``eval_id`` (= sample_id), ``generation``, the responses' columns."""
        if not self.frames:
            return pd.DataFrame(columns=front_columns(self.problem))
        return pd.concat(self.frames, ignore_index=True).rename(columns={"sample_id": "eval_id"})


class _Served:
    def __init__(self, full, name):
        self.full, self.name = full, name

    def predict(self, X):
        return self.full.evaluate(X)[self.name].to_numpy(float)


# --------------------------------------------------------------------------- fronts and hypervolume

def reference_point(section, problem):
    """The hypervolume's reference point, its rule and the baseline's full-model objectives (None when explicit),
    by :func:`pipeline.moo.reference_from` (one rule for refine, the audit and the report).

    Returns
    -------
    (ndarray (n_obj,), str, dict or None)
    """
    ref, rule, F = reference_from(section, lambda: baseline_objectives(problem))
    return ref, rule, None if F is None else dict(zip(objective_names(problem), map(float, F)))


# --------------------------------------------------------------------------- the stage

def _point(row, problem):
    """A front row as a JSON record: design, eval_id, derived quantities, objectives, limited responses."""
    return jsonable({"design": problem.space.record(row), "eval_id": int(row["eval_id"]),
                     **{k: float(row[k]) for k in (*problem.derived_names, *served(problem))}})


def audit(section, problem, store):
    """NSGA-II on the full model; returns ``(front, record)`` (module docstring).

    Parameters
    ----------
    section : AuditSection
        ``pop_size``, ``n_gen``, ``seed``, ``n_jobs``, ``batch_size``,
        ``reference_factor``, ``reference_point``.
    problem : Problem
    store : BatchStore
        The stage's checkpoints.

    Returns
    -------
    front : DataFrame
        :func:`front_columns`, sorted by the first objective.
    record : dict
        JSON-able: what ``audit.json`` holds.
    """
    t0 = time.perf_counter()
    full = FullModel(problem, section, store)
    _, _, _, stats = run_nsga2(SurrogateStudy(full.models(), problem), section)
    seen = full.history()
    OBJ = objective_names(problem)
    front = seen.iloc[verified_front(seen, OBJ, problem.space.names)][front_columns(problem)].reset_index(drop=True)
    ref, rule, baseline = reference_point(section, problem)
    n_cond = len(problem.condition_labels())
    record = {
        "budget": {"pop_size": section.pop_size, "n_gen": section.n_gen, "seed": section.seed,
                   "planned_designs": section.pop_size * section.n_gen},
        "evaluations": int(len(seen)), "designs": int(len(seen[list(problem.space.names)].drop_duplicates())),
        "simulations": int(len(seen) * n_cond), "n_conditions": n_cond,
        "reference_simulations": 0 if baseline is None else n_cond,
        "n_failed": int((seen["status"] != "ok").sum()), "n_feasible": int(seen["feasible"].astype(bool).sum()),
        "n_front": int(len(front)), "batches": full.batches, "nsga2": stats,
        "hypervolume": hypervolume(front[list(OBJ)].to_numpy(float), ref),
        "reference_point": dict(zip(OBJ, map(float, ref))), "reference_rule": rule, "baseline": baseline,
        "knee": None, **{f"best_{o}": None for o in OBJ},
    }
    if len(front):
        F = front[list(OBJ)].to_numpy(float)
        i, details = Scalarization("knee", F, names=OBJ).choose(F)
        record.update(knee={**_point(front.iloc[i], problem), "definition": details["definition"]},
                      **{f"best_{o}": _point(front.iloc[int(np.argmin(F[:, j]))], problem) for j, o in enumerate(OBJ)})
    record["wall_time_s"] = round(time.perf_counter() - t0, 3)
    return front, jsonable(record)


def run(inputs, section, problem, store):
    """Stage adapter (:mod:`pipeline.graph`): no inputs -> ``audit_front.csv``, ``audit.json``."""
    front, record = audit(section, problem, store)
    return {"audit_front.csv": front, "audit.json": record}
