"""The multi-objective tools (pipeline.moo) against brute force and hand values."""
import numpy as np
import pandas as pd
import pytest

from pipeline.moo import Scalarization, decision_set, hypervolume, reference_from, verified_front
from pipeline.moo.infill import exclusion, farthest_picks, hypervolume_picks, is_new, zone_radius


def _brute_front(F):
    return [i for i, f in enumerate(F) if not np.any(np.all(F <= f, axis=1) & np.any(F < f, axis=1))]


def test_verified_front_is_the_feasible_non_dominated_set_once_per_design():
    rng = np.random.default_rng(3)
    n = 200
    table = pd.DataFrame({"x": rng.integers(0, 150, n).astype(float), "f1": rng.random(n), "f2": rng.random(n),
                          "feasible": rng.random(n) > 0.3, "status": np.where(rng.random(n) > 0.1, "ok", "failed")})
    table.loc[5, ["f1", "f2"]] = [np.nan, 0.0]  # a non-finite row never counts
    rows = verified_front(table, ["f1", "f2"], ["x"])
    ok = table[table["feasible"] & (table["status"] == "ok") & np.isfinite(table["f1"])
               & ~table[["x"]].duplicated()]
    expect = ok.iloc[_brute_front(ok[["f1", "f2"]].to_numpy())].sort_values(["f1", "f2"]).index
    assert list(rows) == list(expect)


def test_hypervolume_of_a_hand_staircase_and_the_reference_rule():
    assert hypervolume([[1, 3], [2, 2], [3, 1], [3.5, 3.5]], [4, 4]) == pytest.approx(3 + 2 + 1, rel=1e-12)

    class Section:
        reference_point, reference_factor = None, 1.1

    ref, rule, F = reference_from(Section(), lambda: np.array([2.0, 100.0]))
    assert ref == pytest.approx([2.2, 110.0]) and "1.1 x" in rule and F == pytest.approx([2.0, 100.0])
    Section.reference_point = [5.0, 6.0]
    assert reference_from(Section(), lambda: 1 / 0)[0] == pytest.approx([5.0, 6.0])  # not called when explicit


def test_knee_on_three_objectives_and_the_decision_set():
    F = np.array([[0.0, 1.0, 1.0], [1.0, 0.0, 1.0], [1.0, 1.0, 0.0], [0.3, 0.3, 0.3], [0.31, 0.3, 0.3]])
    i, det = Scalarization("knee", F, names=("a", "b", "c")).choose(F)
    assert i == 3 and det["distance_to_chord"] == pytest.approx((1 - 0.9) / np.sqrt(3))
    assert list(decision_set(F, i, 0.02)) == [3, 4]  # 0.01 apart in a range of 1
    assert list(decision_set(F, i, 0.005)) == [3]
    with pytest.raises(ValueError, match="a_bound"):
        Scalarization("d_bound", F, names=("a", "b", "c"))


def test_hypervolume_picks_are_greedy_and_stop_without_gain():
    ref = np.array([4.0, 4.0])
    verified = np.array([[1.0, 3.0], [3.0, 1.0]])
    cand = np.array([[2.0, 2.0], [1.5, 2.5], [3.5, 3.5], [2.1, 2.1]])
    picks, gains = hypervolume_picks(cand, verified, ref, 4)
    base = hypervolume(verified, ref)
    best = max(range(len(cand)), key=lambda j: hypervolume(np.vstack([verified, cand[[j]]]), ref))
    assert picks[0] == best and gains[0] == pytest.approx(hypervolume(np.vstack([verified, cand[[best]]]), ref) - base)
    assert 2 not in picks  # dominated by the verified front: no gain, never picked
    assert all(g > 0 for g in gains)


def test_exclusion_zones_and_their_radius():
    centres = np.array([[0.5, 0.5], [0.9, 0.9]])
    U = np.array([[0.5, 0.5], [0.5, 0.55], [0.5, 0.7], [0.9, 0.95]])
    g = exclusion(U, centres, np.array([0.1, 0.1]))
    assert g == pytest.approx([1.0, 0.5, -1.0, 0.5])
    assert np.all(exclusion(U, np.empty((0, 2)), 0.1) < 0)
    assert zone_radius(np.array([0.55, 0.5]), [], 0.08) == 0.08
    assert zone_radius(np.array([0.55, 0.5]), centres, 0.08) == pytest.approx(0.16)  # one earlier miss nearby
    assert zone_radius(np.array([0.1, 0.1]), centres, 0.08) == 0.08


def test_farthest_picks_spread_and_skip_known_designs():
    U = np.array([[0.0, 0.0], [0.01, 0.0], [1.0, 1.0], [0.5, 0.5]])
    known = np.array([[0.0, 0.0]])
    picks = farthest_picks(U, 2, known)
    assert picks == [2, 3]
    assert list(is_new(U, known)) == [False, True, True, True]


def test_integer_repair_rounds_only_the_integer_columns_of_any_mask():
    from pipeline.moo.repair import integer_repair

    X = np.array([[0.26, 2.6, 7.4, 0.5], [0.74, 9.9, -3.0, 0.25]])
    out = integer_repair([1, 2], [0, 2, 0, 0], [1, 5, 6, 1])._do(None, X)
    assert out[:, [0, 3]] == pytest.approx(X[:, [0, 3]])  # continuous columns untouched
    assert out[:, 1].tolist() == [3.0, 5.0] and out[:, 2].tolist() == [6.0, 0.0]  # rounded, then clipped
    assert integer_repair([], [0], [1])._do(None, X[:, :1]) == pytest.approx(X[:, :1])


def test_integer_levels_step_one_variable_at_a_time_within_the_bounds():
    from pipeline.moo.repair import integer_levels

    x = np.array([0.3, 2.0, 5.0])
    assert integer_levels(x, [1, 2], [0, 2, 1], [1, 4, 5]) == [(2, 5), (3, 5), (2, 4)]  # 1 and 6 are outside
    assert integer_levels(np.array([0.1, 3.2]), [1], [0, 2], [1, 5]) == [(3,), (2,), (4,)]
