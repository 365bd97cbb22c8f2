"""The gaps of a two-objective front and the designs halfway across them (pipeline.moo.gaps), and the refine
stage's filling of the verified front's gaps on a closed-form full model (pipeline.stages.refine_gaps)."""
import numpy as np
import pandas as pd
import pytest

from pipeline.config import parse_config
from pipeline.model.parameters import DESIGN_VARIABLES
from pipeline.model.study import crank_length_of
from pipeline.moo import hypervolume, verified_front
from pipeline.moo.gaps import front_gaps, midpoint
from pipeline.problem import problem_features
from pipeline.problems import problem_of
from pipeline.stages.refine_gaps import fill_gaps

# two quadratic bowls in the unit cube: the Pareto set is the segment from A to B (n fixed at 3)
A = np.array([0.5, 0.2, 0.2, 0.3, 1.0 / 3.0])
B = np.array([0.5, 0.8, 0.8, 0.7, 1.0 / 3.0])
REF = np.array([6.0, 12000.0])


@pytest.fixture(scope="module")
def problem():
    return problem_of(parse_config({"refine": {"n_jobs": 2}, "audit": {"reference_point": REF.tolist()}}))


def _responses(X, ids, problem):
    U = problem.space.to_unit(X)
    df = pd.DataFrame(X, columns=list(DESIGN_VARIABLES))
    df["n"] = df["n"].round().astype(np.int64)
    df.insert(0, "sample_id", np.asarray(ids, dtype=np.int64))
    L2 = crank_length_of(X, problem.params)
    df["L2"] = L2
    df["f1"] = 1.0 + 4.0 * ((U - A) ** 2).sum(axis=1)
    df["f2"] = 2000.0 * (1.0 + 4.0 * ((U - B) ** 2).sum(axis=1))
    df["max_rms"], df["stop_contact"], df["status"], df["message"] = 5.0, False, "ok", ""
    df["feasible"] = (L2 >= problem.study.L2_min) & (L2 <= problem.study.L2_max)
    return df


def _on_segment(t, problem):
    return problem.space.from_unit(A + np.asarray(t, float)[:, None] * (B - A))


def test_front_gaps_are_the_rectangles_between_neighbours():
    F = np.array([[3.0, 1.0], [1.0, 5.0], [2.0, 2.0]])
    order, areas = front_gaps(F)
    assert order.tolist() == [1, 2, 0]
    assert np.allclose(areas, [(2 - 1) * (5 - 2), (3 - 2) * (2 - 1)])
    with pytest.raises(ValueError, match="two objectives"):
        front_gaps(np.ones((3, 3)))


def test_the_midpoint_of_two_designs_on_one_level_is_halfway_in_the_unit_cube(problem):
    a, b = _on_segment([0.0, 1.0], problem)
    x = midpoint(a, b, problem.space)
    assert np.allclose(problem.space.to_unit(x[None, :])[0], 0.5 * (A + B), atol=1e-9)
    assert x[4] == a[4]


def test_the_midpoint_in_the_isu_features_keeps_the_orifice_area_halfway(problem):
    feats = problem_features(problem)
    space = problem.space
    a = np.array([0.59, 0.36, 0.0027, 0.0064, 4.0])  # n Dz^2 = 29.2 mm^2
    b = np.array([0.59, 0.36, 0.0033, 0.0120, 3.0])  # n Dz^2 = 32.7 mm^2
    x = midpoint(a, b, space, feats)
    lo, hi = np.array(feats.lower), np.array(feats.upper)
    scaled = lambda v: (feats(v) - lo) / (hi - lo)
    assert np.allclose(scaled(x), 0.5 * (scaled(a) + scaled(b)), atol=1e-7)
    assert x[4] == 4.0  # a's number of orifices ...
    area = lambda v: v[4] * v[2] ** 2
    assert area(x) == pytest.approx(((np.sqrt(area(a)) + np.sqrt(area(b))) / 2) ** 2, rel=1e-6)
    # ... unless a's cannot reach the target area within Dz's bounds: then b's
    a5 = np.array([0.59, 0.36, 0.0020, 0.0064, 5.0])  # the smallest Dz on five orifices
    b2 = np.array([0.59, 0.36, 0.0021, 0.0064, 2.0])
    y = midpoint(a5, b2, space, feats)
    assert y[4] == 2.0 and np.allclose(scaled(y), 0.5 * (scaled(a5) + scaled(b2)), atol=1e-7)


def test_filling_the_gaps_puts_designs_on_the_front_between_its_neighbours(problem):
    X = _on_segment([0.0, 0.6, 1.0], problem)
    data = _responses(X, np.arange(3), problem)
    calls = []

    def full_model(Xn, reasons, first_id, round_no):
        calls.append((len(Xn), round_no))
        return _responses(np.asarray(Xn, float), first_id + np.arange(len(Xn)), problem).assign(
            round=np.int64(round_no), reason=list(reasons))

    section = problem.config.refine
    hv0 = hypervolume(data[["f1", "f2"]].to_numpy(float), REF)
    gaps = fill_gaps(data, 100, 9, section, problem, full_model, REF, budget=7)
    assert 0 < len(gaps) <= 7 and gaps["reason"].str.startswith("gap: halfway between samples").all()
    assert [c[0] for c in calls] == [2, 2, 2, 1] and [c[1] for c in calls] == [9, 10, 11, 12]
    assert gaps["sample_id"].tolist() == list(range(100, 100 + len(gaps)))
    # every midpoint of two designs on the segment is on it: each is on the verified front
    both = pd.concat([data, gaps.drop(columns=["round", "reason"])], ignore_index=True)
    rows = verified_front(both, ("f1", "f2"), problem.space.names)
    assert set(gaps["sample_id"]) <= set(both["sample_id"].iloc[rows])
    t = (problem.space.to_unit(problem.space.array(gaps)) - A)[:, 1] / (B - A)[1]
    assert np.allclose(problem.space.to_unit(problem.space.array(gaps)), A + t[:, None] * (B - A), atol=1e-7)
    # the first two halve the two gaps between 0, 0.6 and 1 (largest first)
    assert np.allclose(np.sort(t[:2]), [0.3, 0.8], atol=1e-7)
    assert hypervolume(both[["f1", "f2"]].to_numpy(float)[rows], REF) > hv0


def test_no_gap_designs_without_a_budget_or_a_gap(problem):
    data = _responses(_on_segment([0.0, 1.0], problem), np.arange(2), problem)

    def full_model(*args):
        raise AssertionError("nothing to simulate")

    section = problem.config.refine
    assert fill_gaps(data, 10, 1, section, problem, full_model, REF, budget=0).empty
    one = _responses(_on_segment([0.5], problem), np.arange(1), problem)
    assert fill_gaps(one, 10, 1, section, problem, full_model, REF, budget=5).empty
