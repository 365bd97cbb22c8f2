"""The compass search from a verified front's extremes (pipeline.moo.walk) on a problem with a known front.

f1 = u0 and f2 = 1 - sqrt(u0) + u1 (+ a jump of 5 where u0 > JUMP_AT, a "regime" beyond which f2 is useless):
the Pareto set is u1 = 0, u0 in [0, JUMP_AT], so the true extremes are f1 = 0 and f2 = 1 - sqrt(JUMP_AT). The
given designs lie in the middle of the square, away from both; the walk must extend the front at both tails,
locate the jump from its feasible side to within the walk's smallest step, and plan only new, valid designs.
u2 is an integer variable of three levels that does not enter the objectives.
"""
import numpy as np
import pytest
from scipy.stats import qmc

from pipeline.moo import hypervolume, non_dominated
from pipeline.moo.walk import EDGE_DESIGNS, MIN_EDGE_STEP, MIN_STEP, ExtremeWalk

JUMP_AT = 0.8
REF = np.array([1.1, 1.1])
LEVELS = np.array([0.0, 0.5, 1.0])  # u2's levels in the unit cube


def _objectives(U):
    f2 = 1.0 - np.sqrt(U[:, 0]) + U[:, 1] + 5.0 * (U[:, 0] > JUMP_AT)
    return np.column_stack([U[:, 0], f2])


def _given():
    U = qmc.LatinHypercube(d=3, rng=3).random(30)
    U[:, 0] = 0.3 + 0.4 * U[:, 0]  # u0 in [0.3, 0.7]
    U[:, 1] = 0.2 + 0.8 * U[:, 1]  # u1 in [0.2, 1]
    U[:, 2] = LEVELS[np.minimum((U[:, 2] * 3).astype(int), 2)]
    return U


def _walk(budget, valid=None, edges=False):
    """The walk as refine runs it (pipeline.stages.refine_walk): with ``edges``, its last EDGE_DESIGNS designs
    bisect the edges its steps crossed (compass steps when there are none)."""
    U0 = _given()
    walk = ExtremeWalk(U0, _objectives(U0), np.ones(len(U0), bool), REF, np.array([0.0, 0.0, 0.5]), valid=valid)
    planned, spent = [], 0
    while spent < budget:
        last = edges and budget - spent <= EDGE_DESIGNS
        U, notes = walk.plan(budget - spent, edges=last)
        if last and not len(U):
            U, notes = walk.plan(budget - spent)
        if not len(U):
            break
        walk.tell(U, _objectives(U), np.ones(len(U), bool), notes)
        planned.append(U)
        spent += len(U)
    return U0, np.vstack(planned), walk


def test_the_walk_extends_both_tails_of_the_front():
    U0, U, walk = _walk(60)
    F0, F = _objectives(U0), _objectives(np.vstack([U0, U]))
    assert len(U) <= 60
    front0 = F0[non_dominated(F0)]
    assert front0[:, 0].min() > 0.29 and front0[:, 1].min() > 0.35  # the premise: both tails are short
    hv0, hv = hypervolume(F0, REF), hypervolume(F, REF)
    best = hypervolume(np.column_stack([np.linspace(0, JUMP_AT, 400), 1 - np.sqrt(np.linspace(0, JUMP_AT, 400))]),
                       REF)
    assert hv - hv0 > 0.6 * (best - hv0)  # most of the missing hypervolume is found
    ok = F[:, 1] < 1.0  # off the jump
    assert F[ok, 0].min() < 0.1  # the f1 tail reaches near its true extreme (0)
    u0_best = np.vstack([U0, U])[ok][np.argmin(F[ok, 1]), 0]
    assert JUMP_AT - 4 * MIN_STEP <= u0_best <= JUMP_AT  # the f2 tail runs up to the jump, from its good side
    assert walk.hypervolume() == pytest.approx(hv)


def test_the_walk_plans_new_valid_designs_on_the_levels_and_is_deterministic():
    valid = lambda U: U[:, 1] <= 0.9  # a region the model cannot represent
    for edges in (False, True):
        U0, U, _ = _walk(40, valid, edges)
        assert np.all(valid(U)) and np.all((U >= 0) & (U <= 1))
        assert np.all(np.isin(U[:, 2], LEVELS))
        every = np.vstack([U0, U])
        assert len(np.unique(every.round(12), axis=0)) == len(every)  # no design twice
        np.testing.assert_array_equal(U, _walk(40, valid, edges)[1])


def test_the_walks_last_designs_locate_the_edge_its_steps_crossed():
    """The f2 tail's best design sits just short of the jump at u0 = JUMP_AT (f2 falls towards it): the compass
    steps stop up to a few of their smallest steps short; the edge phase halves the distance to the design past
    the jump each time, to within MIN_EDGE_STEP. (Here f2 is flat near the jump, so that is worth less than the
    compass's last steps at the f1 tail; on the ISU's stop-regime cliff f1 falls 1.1 per mm of Dz up to it.)"""
    budget = 60
    U0, U_plain, _ = _walk(budget)
    _, U_edges, _ = _walk(budget, edges=True)
    np.testing.assert_array_equal(U_edges[:-EDGE_DESIGNS][: len(U_plain) - EDGE_DESIGNS],
                                  U_plain[: len(U_plain) - EDGE_DESIGNS])  # the same walk up to its last designs

    def gap(U):
        F = _objectives(np.vstack([U0, U]))
        ok = F[:, 1] < 1.0
        return JUMP_AT - np.vstack([U0, U])[ok][np.argmin(F[ok, 1]), 0]

    assert 0 <= gap(U_edges) <= 2 * MIN_EDGE_STEP < gap(U_plain)
