"""The linkage's part of the force law read from spline tables (pipeline.model.ride.law_table).

Independent values: the exact law at every stage (``law_table`` off), at
random travels the table's check never saw, and across the study's designs,
temperatures and equations of state; the reach limits where the table must
give way to the exact law.
"""
import numpy as np
import pytest

from pipeline.model import BASELINE_DESIGN, RideSettings, StudySettings, evaluate_designs, sun2025
from pipeline.model import ride
from pipeline.model.ride import law_table
from pipeline.model.ride.columns import C_LAW, C_LAWIH, C_LAWN, C_LAWW0, C_LJA, C_LRE, N_COLS

P = sun2025()
FIRST_OPTIMUM = (0.594, 0.360, 3.23e-3, 8.66e-3, 4)  # MODEL.md 6.1: a calm orbit and a rebound-stop orbit at 1 Hz
SOFT_SHORT = (0.35, 0.20, 6e-3, 12e-3, 2)  # the shortest arm and rod of the design space: the reach is nearest
BASE = tuple(BASELINE_DESIGN[k] for k in ("L1", "L3", "Dz", "Dd", "n"))


def _exact(row):
    q = row.copy()
    q[C_LAW] = -1.0
    return q


def _domain(row):
    return row[C_LAWW0], row[C_LAWW0] + row[C_LAWN] / row[C_LAWIH]


@pytest.mark.parametrize("design", [FIRST_OPTIMUM, SOFT_SHORT, BASE])
@pytest.mark.parametrize("eos", ["bb", "ideal_isothermal", "ideal_adiabatic"])
def test_tabulated_law_is_the_exact_law_at_random_states(design, eos):
    """At 2,000 random travels and rates in and past the table (not its knots nor its check points),
    acceleration, side force, spring and damper force and motion ratio agree with the exact law to 1e-8
    of their largest magnitude between the stops, and the status codes are the same."""
    cases = ride.build_cases(*design, [20.0, 120.0], 2.0, 0.05, P, eos=eos)
    rng = np.random.default_rng(1)
    for row in cases.P:
        assert row[C_LAW] >= 0
        lo, hi = _domain(row)
        assert lo < row[C_LRE] and hi > row[C_LJA]  # the table reaches past both stops
        exact = _exact(row)
        w = rng.uniform(lo - 0.05, hi + 0.05, 2000)
        wd = rng.uniform(-3, 3, 2000)
        phase = rng.uniform(0, 2 * np.pi, 2000)
        sn, cs = np.sin(phase), np.cos(phase)
        xs = 0.05 * sn - w  # the road q = A sin: travel w = q - x_s
        vs = 0.05 * row[ride.C_OMEGA] * cs - wd
        a = np.array([ride.ISU.forces(*z, row, cases.tables)[:8] for z in zip(sn, cs, xs, vs)])
        b = np.array([ride.ISU.forces(*z, exact, cases.tables)[:8] for z in zip(sn, cs, xs, vs)])
        np.testing.assert_array_equal(a[:, 7], b[:, 7])
        ok = b[:, 7] == ride.OK
        assert ok.sum() > 1500
        between = ok & (w >= row[C_LRE]) & (w <= row[C_LJA])
        for k in (0, 1, 3, 4, 5):  # acc, F_cs, F_k, F_c, G
            scale = np.abs(b[between, k]).max()
            np.testing.assert_allclose(a[ok, k], b[ok, k], rtol=0, atol=1e-8 * scale, err_msg=str(k))


def test_the_table_stops_short_of_the_reach_and_the_exact_law_finds_its_limit():
    """The shortest arm reaches the vertical within the table's span: the table ends before it, and the
    travel where the exact law first fails gives the same failure code with and without the table."""
    cases = ride.build_cases(*SOFT_SHORT, 20.0, 1.0, 0.05, P)
    row = cases.P[0]
    lo, hi = _domain(row)
    w = np.linspace(lo - 0.1, hi + 0.1, 20001)
    codes, _ = ride.forces.linkage_grid(w, _exact(row)[None], cases.tables)
    bad = w[codes[0] != ride.OK]
    assert bad.size and (bad < lo).any()  # the linkage's reach ends within 0.1 m of the table
    first_bad_low = bad[bad < 0].max()
    assert lo > first_bad_low
    for ww in (first_bad_low, bad[bad < 0].max() + 1e-5, lo - 1e-6, lo + 1e-6):
        a = ride.ISU.forces(0.0, 1.0, -ww, 0.0, row, cases.tables)
        b = ride.ISU.forces(0.0, 1.0, -ww, 0.0, _exact(row), cases.tables)
        assert a[7] == b[7]


def test_rows_that_share_a_linkage_share_a_table_and_the_reference_eos_has_none():
    cases = ride.build_cases(*np.repeat(np.array([BASE, FIRST_OPTIMUM]), 9, axis=0).T,
                             np.tile(np.repeat([20.0, 70.0, 120.0], 3), 2), np.tile([1.0, 2.0, 3.0], 6), 0.05, P)
    assert len(np.unique(cases.P[:, C_LAW])) == 6  # two designs x three temperatures
    assert cases.tables.shape[0] == 1 + 6  # the dummy reference row, then the six tables
    ref = ride.build_cases(*BASE, 20.0, 1.0, 0.05, P, eos="reference")
    assert (ref.P[:, C_LAW] == -1).all()
    off = ride.build_cases(*BASE, 20.0, 1.0, 0.05, P, law_table=False)
    assert (off.P[:, C_LAW] == -1).all() and off.tables.shape == (1, 2)
    failed = ride.build_cases(0.2, 0.3, 4e-3, 8e-3, 3, 20.0, 1.0, 0.05, P)  # the arm cannot reach: no table
    assert failed.status[0] == "failed" and failed.P[0, C_LAW] == -1 and failed.P.shape == (1, N_COLS)


def test_the_study_reads_the_same_with_and_without_the_tables():
    """Both orbits of the first optimum at 1 Hz (calm and rebound stop) and the baseline's worst reading at
    every condition: every periodic orbit's figures agree with the exact law's to 1e-7."""
    study = StudySettings.grid([20.0, 120.0], [1.0, 3.0], 0.05)
    on = evaluate_designs([FIRST_OPTIMUM, BASE], study, P, ride_settings=RideSettings())
    off = evaluate_designs([FIRST_OPTIMUM, BASE], study, P, ride_settings=RideSettings(law_table=False))
    a, b = on.orbits, off.orbits
    assert len(a.rms_acceleration) == len(b.rms_acceleration) and (a.orbit_periods == b.orbit_periods).all()
    assert (a.orbit_periods > 0).all() and (a.stop_penetration > 0).any()  # periodic, one of them on a stop
    for name in ("rms_acceleration", "peak_acceleration", "max_side_force", "travel_min", "travel_max"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-7, atol=1e-9, err_msg=name)
    np.testing.assert_array_equal(a.basin_share, b.basin_share)
    np.testing.assert_allclose(on.f1, off.f1, rtol=1e-7)
    np.testing.assert_allclose(on.f2, off.f2, rtol=1e-7)


def test_a_spline_check_that_fails_at_static_leaves_the_row_to_the_exact_law(monkeypatch):
    """With a tolerance no spline can meet the table is not built: the row reads the exact law."""
    monkeypatch.setattr(law_table, "RTOL", 0.0)
    cases = ride.build_cases(*BASE, 20.0, 1.0, 0.05, P)
    assert cases.P[0, C_LAW] == -1
