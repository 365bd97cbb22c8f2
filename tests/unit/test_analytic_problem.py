"""The analytic problem (mixed-integer CONSTR, pipeline/problems/analytic.py): its closed-form front, checked
against its own evaluate and against a brute-force search that does not use the closed form."""
from pathlib import Path

import numpy as np
import pytest

from pipeline.config import load_config
from pipeline.moo.fronts import non_dominated
from pipeline.moo.hypervolume import hypervolume
from pipeline.problem import Problem, exact_ok
from pipeline.problems import problem_class, problem_of
from pipeline.problems.analytic import MixedConstr, front_f2, known_front, known_hypervolume

CONFIG = Path(__file__).resolve().parents[2] / "configs" / "constr-mi.yaml"
REF = (1.1, 8.25)  # 1.1 x the baseline's objectives (1, 7.5)


@pytest.fixture(scope="module")
def problem():
    return problem_of(load_config(CONFIG))


def _evaluate(problem, X):
    return problem.evaluate(X, np.arange(len(X))).responses


def test_the_config_names_the_problem_and_it_meets_the_protocol(problem):
    assert problem_class("constr-mi") is MixedConstr
    assert isinstance(problem, Problem)
    assert problem.space.integer.tolist() == [False, True, False]
    assert [o.name for o in problem.objectives] == ["f1", "f2"]
    assert {lim.name for lim in problem.limits if lim.exact} == {"c1"}


def test_the_responses_table_has_the_protocol_columns(problem):
    resp = _evaluate(problem, np.array([[0.5, 3, 0.2], [1.0, 5, 0.0], [2.0, 0, 0.5]]))
    assert list(resp.columns[:4]) == ["sample_id", "x1", "x2", "x3"]
    assert resp["x2"].dtype == np.int64
    assert {"c1", "status", "reason", "message", "f1", "f2", "c2", "feasible"} <= set(resp.columns)
    assert resp["status"].tolist() == ["ok", "ok", "failed"]  # x1 = 2 lies outside the box
    assert resp.loc[2, "reason"] and resp.loc[2, "message"] and not resp.loc[2, "feasible"]
    assert resp["feasible"].tolist()[:2] == [True, True]  # (0.5, 3): c1 = 7.5 >= 6, c2 = 4 / 4.5 <= 1
    assert resp.loc[0, "c2"] == pytest.approx(4 / 4.5) and resp.loc[0, "f2"] == pytest.approx(1.09 * 4 / 0.5)


def test_the_closed_form_front_is_feasible_non_dominated_and_evaluates_to_itself(problem):
    F, X = known_front(200)
    resp = _evaluate(problem, X)
    assert resp["feasible"].all() and exact_ok(problem, X).all()
    np.testing.assert_allclose(resp[["f1", "f2"]].to_numpy(), F, rtol=1e-12)
    assert len(non_dominated(F)) == len(F)


def test_a_design_off_the_front_is_dominated_by_a_front_point(problem):
    F, _ = known_front(2000)
    off = np.array([[0.7, 1, 0.5],    # feasible, but x2 = 0 is allowed at x1 = 0.7
                    [0.6, 1, 0.9],    # the right integer, x3 off 1/2
                    [0.5, 3, 0.5],    # x2 = 3: c2 = 4 / 4.5 holds, a worse piece
                    [0.9, 0, 0.1]])
    resp = _evaluate(problem, off)
    assert resp["feasible"].all()
    for f in resp[["f1", "f2"]].to_numpy():
        assert np.any(np.all(F <= f, axis=1) & np.any(F < f, axis=1)), f


def test_a_brute_force_search_finds_the_closed_form_front(problem):
    """No feasible design of a fine grid beats the closed form's f2 at its f1, the grid's front starts at
    f1 = 4/9 and its hypervolume is the closed form's to within the grid's discretisation."""
    x1 = np.linspace(0.1, 1.0, 2701)
    x3 = np.linspace(0.0, 1.0, 21)
    X = np.array(np.meshgrid(x1, np.arange(6.0), x3, indexing="ij")).reshape(3, -1).T
    resp = _evaluate(problem, X)
    G = resp.loc[resp["feasible"], ["f1", "f2"]].to_numpy()
    assert np.all(G[:, 1] >= front_f2(G[:, 0]) * (1 - 1e-12))
    assert np.isfinite(front_f2(G[:, 0])).all(), "a feasible design left of the front's first f1 = 4/9"
    front = G[non_dominated(G)]
    assert front[:, 0].min() == pytest.approx(4 / 9, abs=1e-3)
    assert hypervolume(front, REF) == pytest.approx(known_hypervolume(REF), rel=2e-3)
    assert hypervolume(front, REF) <= known_hypervolume(REF) + 1e-9


def test_the_exact_hypervolume_matches_a_dense_front():
    F, _ = known_front(20000)
    for ref in (REF, (1.0, 7.0), (1.5, 4.0), (3.0, 20.0)):
        assert hypervolume(F, ref) == pytest.approx(known_hypervolume(ref), rel=1e-4)
    with pytest.raises(ValueError):
        known_hypervolume((0.9, 8.0))


def test_the_baseline_bounds_the_front(problem):
    base = _evaluate(problem, problem.space.array(problem.references["baseline"])).iloc[0]
    assert base["feasible"] and (base["f1"], base["f2"]) == (1.0, 7.5)
    F, _ = known_front(50)
    assert np.all(F < 1.1 * np.array([base["f1"], base["f2"]]))
