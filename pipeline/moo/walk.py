"""A compass search on the full model from the extremes of a verified front, by the hypervolume it adds.

Metamodels are least trustworthy at a front's tails: a corner of the design
space the sample hardly saw, or a regime boundary that the front runs along
(the best designs sit just short of it, where a classifier is least sure).
There the metamodels' picks miss, and the verified front's extremes stay short
of the true ones. This search asks the full model directly: one walker per
objective starts at the verified front's design with the smallest value of it
and polls steps along the coordinates (a compass or pattern search, Kolda,
Lewis & Torczon, SIAM Review 45, 2003, Sec. 3; step expansion on success as in
Rosenbrock's method), each judged by the hypervolume its full-model objectives
add to the verified front. Designs are scaled to the unit cube; an integer
variable steps by one level with the others held.

A front that runs along a regime boundary has its best designs just short of
it (the ISU's lowest f1 within 0.005 mm of Dz of the rebound-stop orbit),
where a step of the search lands past the edge and fails. The walk's last
designs (``plan(k, edges=True)``, :data:`EDGE_DESIGNS`) bisect, from each
walker's base, the distance to the nearest design known past an edge along
each coordinate (a jump beyond the reference point, or a design that failed
or is infeasible), down to :data:`MIN_EDGE_STEP`, beside the walker's step
of its largest gain.

The search is a planner: :meth:`ExtremeWalk.plan` returns the next batch of
designs, the caller evaluates them (on the full model, in parallel) and hands
the results to :meth:`ExtremeWalk.tell`. It is deterministic: the same results
give the same plans.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .fronts import non_dominated
from .hypervolume import hypervolume
from .infill import is_new
from .minimax import minimax_step

#: First step of a continuous coordinate [bound-widths]; doubled after a step that added hypervolume, halved
#: after one that did not, up to :data:`MAX_STEP`; a coordinate whose step falls below :data:`MIN_STEP` is
#: done (three halvings: a regime boundary is located to an eighth of the first step).
FIRST_STEP = 0.02
MAX_STEP = 0.32
MIN_STEP = FIRST_STEP / 8
#: Designs each active walker plans per batch (two cores' worth for two walkers; a constant, so the plans do
#: not depend on the number of processes).
PER_WALKER = 2
#: First trust radius of a walker's minimax steps [bound-widths, infinity norm] (``parts``: an objective that is
#: the largest of smooth parts, :mod:`pipeline.moo.minimax`); twice the step after one that added hypervolume
#: (up to :data:`MAX_STEP`), halved after one that did not, down to :data:`MIN_STEP`.
FIRST_RADIUS = 2 * FIRST_STEP
#: The walk's last designs (of its budget) bisect the steps that crossed an edge: a jump beyond the reference
#: point, or a design that failed or is infeasible (:meth:`ExtremeWalk.plan` ``edges``), down to
#: :data:`MIN_EDGE_STEP` [bound-widths]. Locating one edge from a first step to it takes five halvings; twelve
#: designs give that to two walkers beside their steps of largest gain (README: 4, 8 and 12 measured).
EDGE_DESIGNS = 12
MIN_EDGE_STEP = MIN_STEP / 4
#: A step adds hypervolume when it adds more than this share of the front's (rounding is no gain).
MIN_GAIN_SHARE = 1e-9


@dataclass
class _Direction:
    var: int
    sign: int
    step: float  # bound-widths (an integer variable: one level)
    gain: float = 0.0  # the hypervolume its last step added (> 0: a success)
    tried: bool = False
    edge: float = 0.0  # the distance from the base to the nearest design past an edge this way (0: none known)


@dataclass
class _Walker:
    objective: int | None  # the objective whose extreme it starts from (None: a given start)
    base: int  # row of the walk's table
    directions: list = field(default_factory=list)
    active: bool = True
    radius: float = 0.0  # the trust radius of its minimax steps (0: none)

    def order(self, integer_step):
        """Its directions still worth a step: the one of the largest gain (the pattern move), the untried
        continuous ones, the other successes by gain, the failed ones by step (the largest first), and last the
        untried integer ones (a level is a large step: it rarely lands on the front)."""
        live = [d for d in self.directions if d.step >= MIN_STEP]
        wins = sorted([d for d in live if d.gain > 0], key=lambda d: -d.gain)
        failed = sorted([d for d in live if d.gain <= 0 and d.tried], key=lambda d: -d.step)
        untried = [d for d in live if not d.tried]
        return (wins[:1] + [d for d in untried if integer_step[d.var] == 0] + wins[1:] + failed
                + [d for d in untried if integer_step[d.var] > 0])


class ExtremeWalk:
    """Walkers from the extremes of a verified front, planning steps the caller evaluates.

    Parameters
    ----------
    U : ndarray, shape (k, d)
        Every design evaluated so far, scaled to the unit cube.
    F : ndarray, shape (k, n_obj)
        Their objectives (minimised); rows not ``feasible`` count for nothing.
    feasible : ndarray of bool, shape (k,)
    ref : ndarray, shape (n_obj,)
        The hypervolume's reference point.
    integer_step : ndarray, shape (d,)
        Per variable, 0 for a continuous one, else one level's width in the
        unit cube (an integer variable of levels 2..5: 1/3).
    valid : callable, optional
        ``valid(U) -> ndarray of bool``: designs the model can represent (a
        step to an invalid design is not planned, and counts as a failure).
    objectives : sequence of int, optional
        The objectives whose extremes get a walker (default: every one).
    starts : sequence of int, optional
        Rows of further walkers' first bases (e.g. the design a selection
        rule chooses on the front), after the extremes' (a row that is
        already a walker's base is skipped).
    parts : dict, optional
        Objective index -> ndarray, shape (k, m): the smooth parts whose
        largest that objective is (the ISU's f2: the peak side force per
        condition). The walker from that objective's extreme then plans, as
        the first of its :data:`PER_WALKER` designs of a batch, the
        trust-region step of :func:`~pipeline.moo.minimax.minimax_step` on the
        continuous coordinates (the other objectives kept below the reference
        point), which follows a kink of the maximum (two parts equal) where
        steps along the coordinates leave it; :meth:`tell` then needs the
        planned designs' parts.
    """

    def __init__(self, U, F, feasible, ref, integer_step, valid=None, objectives=None, starts=(), parts=None):
        self.U = np.atleast_2d(np.asarray(U, float))
        self.F = np.atleast_2d(np.asarray(F, float))
        self.ok = np.asarray(feasible, bool) & np.all(np.isfinite(self.F), axis=1)
        self.ref = np.asarray(ref, float)
        self.integer_step = np.asarray(integer_step, float)
        self.valid = valid
        self.parts = {int(j): np.atleast_2d(np.asarray(p, float)) for j, p in (parts or {}).items()}
        self.origin = np.full(len(self.U), -1)  # the walker that planned each row (-1: given)
        self.walkers = []
        front = self._front()
        for j in range(self.F.shape[1]) if objectives is None else objectives:
            if not len(front):
                break
            best = int(front[np.argmin(self.F[front, j])])
            if best not in [w.base for w in self.walkers]:
                self.walkers.append(_Walker(j, best, self._directions(), radius=FIRST_RADIUS * (j in self.parts)))
        for row in starts:
            if int(row) not in [w.base for w in self.walkers]:
                self.walkers.append(_Walker(None, int(row), self._directions()))

    def _directions(self):
        return [_Direction(v, s, FIRST_STEP if self.integer_step[v] == 0 else float(self.integer_step[v]))
                for v in range(self.U.shape[1]) for s in (-1, 1)]

    def _front(self):
        rows = np.flatnonzero(self.ok & np.all(self.F < self.ref, axis=1))
        return rows[non_dominated(self.F[rows])] if len(rows) else rows

    def hypervolume(self):
        """Of the feasible rows evaluated so far (given and planned)."""
        return hypervolume(self.F[self.ok], self.ref)

    def _step(self, w, d):
        """The step of direction ``d`` from the walker's base, clipped to the bounds and, for a continuous
        variable, shortened (halving, no evaluation needed) until the design is ``valid``; None when no step
        of at least :data:`MIN_STEP` is left."""
        base = self.U[w.base]
        step = d.step
        while step >= MIN_STEP or self.integer_step[d.var] > 0:
            u = base.copy()
            u[d.var] = np.clip(base[d.var] + d.sign * step, 0.0, 1.0)
            moved = abs(u[d.var] - base[d.var])
            if self.integer_step[d.var] > 0:
                return u if moved > 0.5 * step and (self.valid is None or self.valid(u[None])[0]) else None
            if moved < MIN_STEP:
                return None
            if self.valid is None or self.valid(u[None])[0]:
                return u
            step /= 2
        return None

    def plan(self, k, edges=False):
        """Up to ``k`` new designs, :data:`PER_WALKER` per active walker (fewer when its directions run out).

        With ``edges`` (the walk's last :data:`EDGE_DESIGNS`), per walker that
        knows an edge: its step of largest gain, then designs halfway to its
        known edges (:meth:`_plan_edges`); none when no walker knows one (the
        caller then plans the compass steps).

        Returns
        -------
        U : ndarray, shape (m, d)
        notes : list of dict
            Per design: ``walker`` (its index), ``objective`` (the index of the
            objective whose extreme the walker started from, None for a given
            start), ``base`` (row of the walk's table it steps from), ``var``,
            ``step`` (signed, in the unit cube: bound-widths), ``edge`` (a
            bisection of an edge).
        """
        if edges:
            return self._plan_edges(k)
        U, notes = [], []
        for i, w in enumerate(self.walkers):
            if not w.active:
                continue
            mine = 0
            u, stalled = self._minimax(w) if w.radius >= MIN_STEP and len(U) < k else (None, False)
            if u is not None and is_new(u[None], np.vstack([self.U, *U]) if U else self.U)[0]:
                U.append(u)
                notes.append({"walker": i, "objective": w.objective, "base": w.base, "var": None,
                              "step": float(np.abs(u - self.U[w.base]).max()), "direction": None})
                mine += 1
            elif u is not None or stalled:
                w.radius /= 2  # no step the models trust, or one evaluated before: a closer look
            for d in w.order(self.integer_step):
                if mine == PER_WALKER or len(U) == k:
                    break
                u = self._step(w, d)
                if u is None:  # at a bound, or at the edge of the designs the model can represent
                    d.tried, d.step = True, 0.0
                    continue
                if not is_new(u[None], np.vstack([self.U, *U]) if U else self.U)[0]:
                    self._failed(d)  # evaluated before: no gain to find there
                    continue
                d.tried = True
                U.append(u)
                notes.append({"walker": i, "objective": w.objective, "base": w.base, "var": d.var,
                              "step": float(u[d.var] - self.U[w.base, d.var]), "direction": d})
                mine += 1
            if not mine:
                w.active = False
        return np.array(U).reshape(-1, self.U.shape[1]), notes

    def _plan_edges(self, k):
        """Per walker, up to :data:`PER_WALKER` designs: the step of its largest gain first (a walker on its
        way keeps going), then halfway from its base to the edges known along its continuous directions, the
        nearest first (none when no edge is known or the edges are located to :data:`MIN_EDGE_STEP`); a walker
        that knows no edge plans nothing (the caller plans compass steps when no walker knows one)."""
        U, notes = [], []
        for i, w in enumerate(self.walkers):
            if not w.active:
                continue
            mine = 0
            wins = [d for d in w.order(self.integer_step)[:1] if d.gain > 0]
            edges = sorted([d for d in w.directions if d.edge >= 2 * MIN_EDGE_STEP and self.integer_step[d.var] == 0],
                           key=lambda d: d.edge)
            if not edges:
                continue
            for d in wins + edges:
                if mine == PER_WALKER or len(U) == k:
                    break
                edge = d in edges
                if edge:
                    u = self.U[w.base].copy()
                    u[d.var] = np.clip(u[d.var] + d.sign * d.edge / 2, 0.0, 1.0)
                    if self.valid is not None and not self.valid(u[None])[0]:
                        u = None
                else:
                    u = self._step(w, d)
                if u is None or not is_new(u[None], np.vstack([self.U, *U]) if U else self.U)[0]:
                    if edge:
                        d.edge = 0.0
                    continue
                U.append(u)
                notes.append({"walker": i, "objective": w.objective, "base": w.base, "var": d.var,
                              "step": float(u[d.var] - self.U[w.base, d.var]), "direction": d, "edge": edge})
                mine += 1
        return np.array(U).reshape(-1, self.U.shape[1]), notes

    def _minimax(self, w):
        """The walker's minimax step (:func:`~pipeline.moo.minimax.minimax_step`) on the continuous coordinates
        and whether its radius is to shrink: a coordinate whose move alone leaves the designs the model can
        represent (``valid``; the ISU's L1 at L2's limit) is held and the step solved again, and the step is
        halved until it is valid; (None, True) when the models see no step down, (None, False) while too few
        neighbours give no models."""
        free = np.flatnonzero(self.integer_step == 0)
        P = self.parts[w.objective]
        ok = self.ok & np.all(np.isfinite(P), axis=1)
        if not ok[w.base]:
            return None, False
        P = np.where(ok[:, None], P, np.nan)
        others = np.delete(np.arange(self.F.shape[1]), w.objective)  # kept below the reference point
        base = self.U[w.base]
        lower, upper = np.maximum(-w.radius, -base[free]), np.minimum(w.radius, 1.0 - base[free])
        for _ in range(len(free) + 1):
            delta, predicted = minimax_step(self.U, P, w.base, free, w.radius, lower, upper,
                                            self.F[:, others], self.ref[others])
            if delta is None:
                break
            blocked = False
            for c, dc in enumerate(delta):
                u = base.copy()
                u[free[c]] += dc
                if dc != 0 and self.valid is not None and not self.valid(u[None])[0]:
                    lower[c], upper[c] = (0.0, upper[c]) if dc < 0 else (lower[c], 0.0)
                    blocked = True
            if not blocked:
                break
        while delta is not None and np.abs(delta).max() >= MIN_STEP:
            u = base.copy()
            u[free] = np.clip(u[free] + delta, 0.0, 1.0)
            if self.valid is None or self.valid(u[None])[0]:
                return u, False
            delta = delta / 2
        return None, not np.isnan(predicted)

    def _failed(self, d):
        d.tried, d.gain = True, 0.0
        d.step = d.step / 2 if self.integer_step[d.var] == 0 else 0.0  # an integer level is tried once per base

    def tell(self, U, F, feasible, notes, parts=None):
        """The planned designs' objectives: each step's gain over the front before the batch, each walker to its
        best step that added hypervolume (that direction's step doubled, the failed ones' halved).

        Returns
        -------
        ndarray, shape (m,)
            The hypervolume each design adds to the front before the batch.
        """
        U, F = np.atleast_2d(np.asarray(U, float)), np.atleast_2d(np.asarray(F, float))
        ok = np.asarray(feasible, bool) & np.all(np.isfinite(F), axis=1)
        base_F = self.F[self.ok]
        hv0 = hypervolume(base_F, self.ref)
        gains = np.array([hypervolume(np.vstack([base_F, F[[i]]]), self.ref) - hv0 if ok[i] else 0.0
                          for i in range(len(U))])
        first = len(self.U)
        self.U, self.F = np.vstack([self.U, U]), np.vstack([self.F, F])
        self.ok = np.concatenate([self.ok, ok])
        self.origin = np.concatenate([self.origin, [n["walker"] for n in notes]]).astype(int)
        for j in self.parts:  # a design without its parts is no neighbour of a minimax step
            new = np.full((len(U), self.parts[j].shape[1]), np.nan) if parts is None or j not in parts else parts[j]
            self.parts[j] = np.vstack([self.parts[j], np.atleast_2d(np.asarray(new, float))])
        min_gain = MIN_GAIN_SHARE * max(hv0, 1.0)
        for k, w in enumerate(self.walkers):
            mine = [i for i, n in enumerate(notes) if n["walker"] == k]
            if not mine:
                continue
            for i in mine:
                d = notes[i]["direction"]
                crossed = not (ok[i] and np.all(F[i] < self.ref))  # past an edge: another regime, or no design
                if d is None:  # the minimax step
                    w.radius = min(2 * notes[i]["step"], MAX_STEP) if gains[i] > min_gain else w.radius / 2
                elif notes[i].get("edge"):
                    if gains[i] <= min_gain:
                        d.edge = abs(notes[i]["step"]) if crossed else 0.0
                elif gains[i] > min_gain:
                    d.gain = float(gains[i])
                else:
                    self._failed(d)
                    if crossed and (d.edge == 0.0 or abs(notes[i]["step"]) < d.edge):
                        d.edge = abs(notes[i]["step"])
            best = max(mine, key=lambda i: gains[i])
            if gains[best] <= min_gain:
                self._rebase(w)
            else:
                w.base = first + best
                d = notes[best]["direction"]
                if d is not None:
                    self._moved(w, d.var, notes[best]["step"])
                if notes[best].get("edge"):
                    pass  # halfway to an edge: no compass step grows or comes back
                elif d is None:
                    for e in w.directions:  # a new base: its bounds and edges are to be found again
                        if e.step == 0.0 and self.integer_step[e.var] == 0:
                            e.step, e.tried = FIRST_STEP, False
                elif self.integer_step[d.var] == 0:
                    d.step = min(2 * abs(notes[best]["step"]), MAX_STEP)
                    for e in w.directions:  # a bound or an edge of the valid designs may lie elsewhere from here
                        if e.step == 0.0 and self.integer_step[e.var] == 0:
                            e.step, e.tried = FIRST_STEP, False
                else:  # a new level: its integer directions may be tried again from here
                    for e in w.directions:
                        if self.integer_step[e.var] > 0:
                            e.step, e.tried, e.gain = float(self.integer_step[e.var]), False, 0.0
                    d.gain = float(gains[best])
        return gains

    def _moved(self, w, var, step):
        """The walker's base moved by ``step`` along ``var``: the edges known along it are that much nearer
        (or farther); those along the other coordinates are kept, as estimates."""
        for e in w.directions:
            if e.var == var and e.edge > 0:
                e.edge = max(e.edge - e.sign * step, 0.0)

    def _rebase(self, w):
        """A walker whose base another step has dominated moves to the dominating design nearest to its base
        (unit cube): it walks on from the front, not from behind it."""
        f = self.F[w.base]
        dom = np.flatnonzero(self.ok & np.all(self.F <= f, axis=1) & np.any(self.F < f, axis=1))
        if len(dom):
            dom = dom[np.isin(dom, self._front())] if np.any(np.isin(dom, self._front())) else dom
            w.base = int(dom[np.argmin(np.abs(self.U[dom] - self.U[w.base]).max(axis=1))])
