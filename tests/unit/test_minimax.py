"""The minimax step (pipeline.moo.minimax) and the walk that takes it (ExtremeWalk with ``parts``).

The valley: f2 = max(g_a, g_b) with g_a, g_b = 1 - 0.2 u1 +/- 4 (u0 - 0.3 - 0.3 u1), so f2 = 1 - 0.2 u1 +
4 |u0 - 0.3 - 0.3 u1|: its floor (the kink g_a = g_b) runs along u0 = 0.3 + 0.3 u1 and falls 0.2 per unit of u1,
its walls rise 4 per unit of u0. A step along u1 alone leaves the floor by 0.3 of its length and rises 1.2 - 0.2
= 1.0 per unit: steps along the coordinates are trapped where they start. f1 = 1 + u1 trades against f2 along
the floor, which is the Pareto set. u2 is an integer variable of two levels that enters neither.
"""
import numpy as np
import pytest

from pipeline.moo import hypervolume
from pipeline.moo.minimax import minimax_step, simplex_gradients
from pipeline.moo.walk import MIN_STEP, ExtremeWalk

REF = np.array([2.5, 1.5])


def _parts(U):
    off = 4.0 * (U[:, 0] - 0.3 - 0.3 * U[:, 1])
    return np.column_stack([1.0 - 0.2 * U[:, 1] + off, 1.0 - 0.2 * U[:, 1] - off])


def _objectives(U):
    return np.column_stack([1.0 + U[:, 1], _parts(U).max(axis=1)])


def _given():
    """A floor design at u1 = 0.1 and eight around it (0.02 apart), on level u2 = 0."""
    floor = np.array([0.33, 0.1, 0.0])
    offsets = np.array([(a, b, 0.0) for a in (-0.02, 0.0, 0.02) for b in (-0.02, 0.0, 0.02)])
    return floor + offsets


def test_simplex_gradients_are_exact_for_linear_parts_and_refuse_a_line():
    rng = np.random.default_rng(0)
    U = np.c_[0.5 + 0.05 * rng.standard_normal((12, 3)), np.zeros(12)]
    G = np.array([[1.0, -2.0, 0.5], [3.0, 0.0, -1.0]])
    P = U[:, :3] @ G.T + np.array([1.0, 2.0])
    np.testing.assert_allclose(simplex_gradients(U, P, 0, np.arange(3), 0.2), G, atol=1e-10)
    # neighbours on another level of the fixed coordinate are no neighbours
    U_other = U.copy()
    U_other[1:, 3] = 1.0
    assert simplex_gradients(U_other, P, 0, np.arange(3), 0.2) is None
    # differences along one line do not span two coordinates
    line = np.c_[0.5 + 0.01 * np.arange(6), 0.5 + 0.02 * np.arange(6)]
    assert simplex_gradients(line, line @ np.array([[1.0, 1.0]]).T, 0, np.arange(2), 0.2) is None


def test_the_minimax_step_follows_the_kink_within_its_radius_and_limits():
    U = _given()[:, :2]
    P = _parts(U)
    base = 4  # the floor design
    delta, predicted = minimax_step(U, P, base, np.arange(2), 0.05)
    # the parts are linear: the step lands on the floor (the kink) at the radius' end of u1, as predicted
    np.testing.assert_allclose(delta, [0.3 * 0.05, 0.05], atol=1e-9)
    after = U[base] + delta
    assert _parts(after[None]).max() == pytest.approx(predicted, abs=1e-9)
    assert predicted == pytest.approx(1.0 - 0.2 * (0.1 + 0.05), abs=1e-9)
    # a further value kept below a limit: f1 = 1 + u1 <= 1.12 allows 0.02 of u1
    F1 = 1.0 + U[:, 1:2]
    delta, _ = minimax_step(U, P, base, np.arange(2), 0.05, C=F1, limits=np.array([1.12]))
    assert delta[1] == pytest.approx(0.02, abs=1e-9)
    # the step bounds given are kept: with u0 held at or below the base's, the floor only rises
    delta, _ = minimax_step(U, P, base, np.arange(2), 0.05, lower=np.array([-0.05, -0.05]),
                            upper=np.array([0.0, 0.05]))
    assert delta is None
    delta, _ = minimax_step(U, P, base, np.arange(2), 0.05, upper=np.array([0.006, 0.05]))
    assert delta[0] == pytest.approx(0.006, abs=1e-9) and delta[1] == pytest.approx(0.02, abs=1e-9)
    # at the valley's lower end (u1 at its upper bound) no step lowers the maximum
    end = np.array([0.6, 1.0])
    Ue = end + np.array([(0.0, 0.0), (-0.02, 0.0), (0.02, 0.0), (0.0, -0.02), (0.02, -0.02)])
    delta, predicted = minimax_step(Ue, _parts(Ue), 0, np.arange(2), 0.05)
    assert delta is None and predicted == pytest.approx(_parts(end[None]).max())


def _walk(budget, parts, valid=None):
    U0 = _given()
    walk = ExtremeWalk(U0, _objectives(U0), np.ones(len(U0), bool), REF, np.array([0.0, 0.0, 1.0]), valid=valid,
                       objectives=[1], parts={1: _parts(U0)} if parts else None)
    planned, spent = [], 0
    while spent < budget:
        U, notes = walk.plan(budget - spent)
        if not len(U):
            break
        walk.tell(U, _objectives(U), np.ones(len(U), bool), notes, parts={1: _parts(U)} if parts else None)
        planned.append(U)
        spent += len(U)
    return np.vstack(planned) if planned else np.zeros((0, 3)), walk


def test_the_walk_with_parts_goes_down_the_valley_where_the_compass_is_trapped():
    U_compass, _ = _walk(30, parts=False)
    U_minimax, walk = _walk(30, parts=True)
    f2_start = _objectives(_given())[:, 1].min()
    f2_compass = _objectives(U_compass)[:, 1].min()
    f2_minimax = _objectives(U_minimax)[:, 1].min()
    # the floor falls 0.2 over the whole range of u1: the compass gains under a tenth of it ...
    assert f2_start - f2_compass < 0.02
    # ... the minimax steps reach its far end (u1 = 1, f2 = 0.8) to within a fiftieth of its fall
    assert f2_minimax < 0.8 + 0.004
    assert walk.hypervolume() > hypervolume(_objectives(np.vstack([_given(), U_compass])), REF) + 0.1
    # every planned design is new, in the unit cube, on a level
    assert len(np.unique(U_minimax.round(12), axis=0)) == len(U_minimax)
    assert np.all((U_minimax >= 0) & (U_minimax <= 1)) and set(U_minimax[:, 2]) <= {0.0, 1.0}
    # and the plans are deterministic
    np.testing.assert_array_equal(U_minimax, _walk(30, parts=True)[0])


def test_a_coordinate_blocked_by_the_valid_designs_is_held_not_the_whole_step():
    # u0 may not pass 0.36 (a limit like the ISU's L2 on L1): the floor runs into it at u1 = 0.2; the walk must
    # still go down the floor to the limit, and never plan a design beyond it
    valid = lambda U: U[:, 0] <= 0.36 + 1e-12
    U, _ = _walk(30, parts=True, valid=valid)
    assert np.all(valid(U))
    assert _objectives(U)[:, 1].min() < 1.0 - 0.2 * 0.2 + 4 * MIN_STEP


def test_max_parts_finds_the_columns_an_objective_is_the_maximum_of():
    import pandas as pd

    from pipeline.config import load_config
    from pipeline.problems import problem_of
    from pipeline.stages.refine_walk import max_parts

    problem = problem_of(load_config("configs/paper.yaml"))
    cols = ["side_" + c for c in problem.condition_suffixes()]
    rng = np.random.default_rng(1)
    side = 2000 + 100 * rng.random((5, len(cols)))
    data = pd.DataFrame(side, columns=cols).assign(f1=rng.random(5), f2=side.max(axis=1))
    assert max_parts(data, problem) == {1: cols}  # f2, the peak side force; f1 is no maximum of columns
    data.loc[2, "f2"] += 1.0  # an f2 that is not their maximum on one design
    assert max_parts(data, problem) == {}
    assert max_parts(data.drop(columns=cols[0]), problem) == {}  # a column missing
