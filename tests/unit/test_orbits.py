"""Coexisting steady states (MODEL.md section 6.1) and the worst reading of the study (section 7).

Independent values: MODEL.md's figures (from an independent implementation of
revision 4.1), a tight-tolerance solve_ivp integration (pipeline.model.ride_scipy)
started from the same states, and the same grid run without early assignment.
"""
from dataclasses import replace

import numpy as np
import pytest

from pipeline.model import BASELINE_DESIGN, PAPER_OPTIMUM_DESIGN, RideSettings, StudySettings, evaluate_designs, sun2025
from pipeline.model import ride
from pipeline.model.ride_scipy import simulate_scipy

P = sun2025()
#: The optimum of the first full study run (MODEL.md section 6.1).
FIRST_OPTIMUM = {"L1": 0.594, "L3": 0.360, "Dz": 3.23e-3, "Dd": 8.66e-3, "n": 4}
BUMP = (0.0, 0.5)  # static position, body velocity 0.5 m/s: what a bump does


def _one(design, T, f, A, orbit="worst", params=P, ride_settings=RideSettings()):
    return evaluate_designs([design], StudySettings.grid([T], [f], A, orbit=orbit), params,
                            ride_settings=ride_settings)


@pytest.fixture(scope="module")
def first_1hz():
    """The first study optimum at 20 degC, 1 Hz, 0.05 m on the grid of starts."""
    return _one(FIRST_OPTIMUM, 20.0, 1.0, 0.05)


def test_a_design_with_two_orbits_is_found_with_both(first_1hz):
    """MODEL.md 6.1: calm from rest (RMS 1.13), a rebound-stop orbit from the bump (RMS 7.73, 11 mm), reached by
    11 of the 15 starts."""
    r = first_1hz
    assert r.n_orbits[0, 0] == 2 and r.n_starts[0, 0] == 15 and r.n_failed_starts[0, 0] == 0
    stop, calm = r.orbits.to_records()  # worst first
    assert calm["from_rest"] and not stop["from_rest"]
    assert calm["rms_acceleration"] == pytest.approx(1.13, abs=0.01) and calm["stop_penetration"] == 0
    assert stop["rms_acceleration"] == pytest.approx(7.73, abs=0.03)
    assert stop["stop_penetration"] == pytest.approx(0.011, abs=5e-4) and stop["travel_min"] < P.L_RE
    assert stop["basin_share"] == pytest.approx(11 / 15) and calm["basin_share"] == pytest.approx(4 / 15)
    assert stop["orbit_periods"] == calm["orbit_periods"] == 1
    w0, v0, _ = RideSettings().start_states(P.L_JA, P.L_RE)
    bump = int(np.flatnonzero((w0 == BUMP[0]) & (v0 == BUMP[1]))[0])
    assert r.starts.orbit[bump] == 0  # the bump start rides the stop
    assert r.worst_differs[0] and r.rest_orbit[0, 0] == 1
    assert r.rms[0, 0] == stop["rms_acceleration"] and r.rest_rms[0, 0] == pytest.approx(calm["rms_acceleration"])


def test_both_orbits_agree_with_solve_ivp_from_the_same_starts():
    """An independent implementation (solve_ivp, RK45, tight tolerances) from rest and from the bump."""
    d = [FIRST_OPTIMUM[k] for k in ("L1", "L3", "Dz", "Dd", "n")]
    cases = ride.build_cases(*d, 20.0, 1.0, 0.05, P)
    for start, rms in ((BUMP, 7.71), ((0.0, 0.0), 1.126)):
        ours = ride.simulate_cases(cases, y0=[[-start[0], start[1]]], max_time=150.0)
        ref = simulate_scipy(d, 20.0, 1.0, 0.05, P, rtol=1e-10, atol=1e-12, rms_rtol=1e-7, start=start)
        assert ref["status"] == "ok" and ref["orbit_periods"] == ours.orbit_periods[0] == 1
        assert ours.rms_acceleration[0] == pytest.approx(ref["rms_acceleration"], rel=1e-4)
        assert ours.rms_acceleration[0] == pytest.approx(rms, abs=0.01)
        assert ours.max_side_force[0] == pytest.approx(ref["max_side_force"], rel=2e-4)
        assert ours.stop_penetration[0] == pytest.approx(ref["stop_penetration"], abs=2e-5)


def test_steady_trajectory_from_the_bump_rides_the_stop():
    out = ride.steady_trajectory(FIRST_OPTIMUM, 20.0, 1.0, 0.05, P, start=BUMP, orbits=1)
    assert out["status"] == "ok" and out["rms_acceleration"] == pytest.approx(7.71, abs=0.01)
    h = out["history"]
    assert h["w"].min() < P.L_RE  # past full rebound
    assert np.sqrt(np.mean(h["acc"][:-1] ** 2)) == pytest.approx(out["rms_acceleration"], rel=2e-3)  # 1 ms samples


def test_envelope_rule(first_1hz):
    """MODEL.md 6.1: the largest RMS, peaks, penetration, stop and side force, the smallest travel_min and
    largest travel_max, the worst orbit's orbit length, the longest settle time."""
    r = first_1hz
    o = r.orbits
    e = r.rides.to_dict(0)
    for name in ("rms_acceleration", "peak_acceleration", "max_side_force", "stop_penetration", "stop_force_peak",
                 "travel_max"):
        assert e[name] == o.__dict__[name].max(), name
    assert e["travel_min"] == o.travel_min.min()
    assert e["orbit_periods"] == o.orbit_periods[np.argmax(o.rms_acceleration)]
    assert e["settle_time"] == np.nanmax(r.starts.settle_time)
    # the stop orbit has the larger figures except the side force's ... both read from their own orbit
    assert e["status"] == "ok" and r.f1[0] == pytest.approx(e["rms_acceleration"])  # one condition: sigma = 0


def test_a_period_two_orbit_seen_from_both_phases_is_one_orbit():
    """Lossless stops, the baseline at 0.2 m, 3 Hz: every start reaches the period-2 orbit, some at one phase,
    some at the other (without early assignment, each on its own); the grouping makes it one orbit."""
    lossless = P.replace(c_stop=0.0)
    settings = RideSettings()  # no early assignment: each start on its own
    w0, v0, rest = settings.start_states(P.L_JA, P.L_RE)
    d = [BASELINE_DESIGN[k] for k in ("L1", "L3", "Dz", "Dd", "n")]
    cases = ride.build_cases(*d, 20.0, 3.0, 0.2, lossless)
    res, states = ride.steady_states(cases.take(np.zeros(len(w0), dtype=int)), settings,
                                     y0=np.column_stack([-w0, v0]), max_time=settings.start_max_time)
    assert np.all(res.orbit_periods == 2)
    scale = np.array([0.2, 0.2 * 2 * np.pi * 3.0])
    first = np.abs(res.periodic_state - states[0, 0]) / scale
    phase = first.max(axis=1) < ride.SAME_ORBIT_TOL
    assert phase.any() and (~phase).any()  # both phases among the periodic states found
    other = np.abs(res.periodic_state[~phase] - states[0, 1]) / scale
    assert np.all(other.max(axis=1) < ride.SAME_ORBIT_TOL)  # ... the other phase of the same orbit
    r = _one(BASELINE_DESIGN, 20.0, 3.0, 0.2, params=lossless, ride_settings=settings)
    assert r.n_orbits[0, 0] == 1 and r.orbits.orbit_periods[0] == 2 and r.orbits.basin_share[0] == 1.0


def test_non_periodic_steady_state_is_one_entry_with_orbit_length_zero():
    """MODEL.md 6.1: the paper's optimum at 2 Hz, 9 of 15 starts in a bounded non-periodic motion riding the
    rebound stop (RMS about 8, 14 mm, 154 kN), the start from rest on a calm orbit (RMS 0.71)."""
    r = _one(PAPER_OPTIMUM_DESIGN, 20.0, 2.0, 0.05)
    assert r.n_orbits[0, 0] == 2
    chaos, calm = r.orbits.to_records()
    assert chaos["orbit_periods"] == 0 and chaos["basin_share"] == pytest.approx(9 / 15) and not chaos["from_rest"]
    assert chaos["rms_acceleration"] == pytest.approx(8.2, abs=0.3)  # "only defined to a few per cent"
    assert chaos["stop_penetration"] == pytest.approx(0.014, abs=0.002)
    assert chaos["stop_force_peak"] == pytest.approx(154e3, rel=0.05)
    assert calm["from_rest"] and calm["orbit_periods"] == 1 and calm["rms_acceleration"] == pytest.approx(0.71, abs=0.01)
    assert set(r.starts.method[r.starts.orbit == 0]) == {"non_periodic"}
    assert np.all(r.starts.settle_time[r.starts.orbit == 0] == 150.0)  # each ran to its cap
    assert r.rides.orbit_periods[0] == 0  # the envelope takes the worst orbit's length


def test_a_non_periodic_entry_carries_the_spread_of_its_windows():
    """MODEL.md 6.1: a chaotic window's RMS is only defined to a few per cent. The paper's optimum at 2 Hz: the
    entry's RMS is the largest of its 9 starts' windows, rms_spread their population deviation, n_windows 9,
    checked against the starts run one by one (steady_states, no grouping) from the same grid and caps."""
    st, rs = StudySettings.grid([20.0], [2.0], 0.05), RideSettings()
    r = evaluate_designs([PAPER_OPTIMUM_DESIGN], st, P, ride_settings=rs)
    w0, v0, rest = rs.start_states(P.L_JA, P.L_RE)
    d = PAPER_OPTIMUM_DESIGN
    cases = ride.build_cases(d["L1"], d["L3"], d["Dz"], d["Dd"], d["n"], 20.0, 2.0, 0.05, P, law_table=rs.law_table)
    cap = np.where(np.arange(len(w0)) == rest, rs.max_time, rs.start_max_time)
    own, _ = ride.steady_states(cases.take(np.zeros(len(w0), dtype=int)), rs, y0=np.column_stack([-w0, v0]),
                                max_time=cap)
    chaotic = own.method == "non_periodic"
    assert chaotic.sum() == 9
    np.testing.assert_array_equal(chaotic, r.starts.orbit == 0)  # the same starts make the entry
    chaos, calm = r.orbits.to_records()
    assert chaos["orbit_periods"] == 0 and chaos["n_windows"] == 9
    assert chaos["rms_acceleration"] == own.rms_acceleration[chaotic].max()  # the value stays the envelope's
    assert chaos["rms_spread"] == pytest.approx(np.std(own.rms_acceleration[chaotic]), rel=1e-12, abs=0.0)
    assert 0.0 < chaos["rms_spread"] < 0.05 * chaos["rms_acceleration"]  # a few per cent, not zero
    assert (calm["orbit_periods"], calm["rms_spread"], calm["n_windows"]) == (1, 0.0, 1)
    # f1 rests on the chaotic entry in the worst reading, not from rest (the calm orbit)
    nonperiodic, spread_max = r.f1_nonperiodic()
    assert nonperiodic[0] and spread_max[0] == chaos["rms_spread"]
    nonperiodic, spread_max = r.f1_nonperiodic("from_rest")
    assert not nonperiodic[0] and spread_max[0] == 0.0
    # two of those starts alone (each with the grid's cap): the entry of two windows, spread half their
    # difference; one alone: one window, its spread not measured (0.0)
    w, v = r.starts.w0[chaotic][:2], r.starts.v0[chaotic][:2]
    rs = replace(rs, max_time=rs.start_max_time)  # the first start stands for rest here
    pair = ride.condition_orbits(cases, rs, w, v, 0, np.array([0]), np.array([0])).orbits
    a, b = own.rms_acceleration[chaotic][:2]
    assert pair.orbit_periods.tolist() == [0] and pair.n_windows.tolist() == [2]
    assert pair.rms_acceleration[0] == max(a, b) and pair.rms_spread[0] == pytest.approx(abs(a - b) / 2, rel=1e-12)
    one = ride.condition_orbits(cases, rs, w[:1], v[:1], 0, np.array([0]), np.array([0])).orbits
    assert (one.orbit_periods[0], one.n_windows[0], one.rms_spread[0]) == (0, 1, 0.0)


def test_periodic_orbits_are_one_window_with_no_spread(first_1hz):
    o = first_1hz.orbits
    assert np.all(o.orbit_periods == 1) and len(o) == 2
    assert o.rms_spread.tolist() == [0.0, 0.0] and o.n_windows.tolist() == [1, 1]
    assert o.n_windows.dtype == np.int64
    nonperiodic, spread_max = first_1hz.f1_nonperiodic()
    assert not nonperiodic[0] and spread_max[0] == 0.0


def test_from_rest_reading_runs_one_start():
    r = _one(FIRST_OPTIMUM, 20.0, 1.0, 0.05, orbit="from_rest")
    assert r.n_starts[0, 0] == 1 and r.n_orbits[0, 0] == 1 and len(r.starts) == 1
    assert r.rms[0, 0] == pytest.approx(1.126, abs=0.005) and not r.worst_differs[0]
    assert r.orbits.from_rest[0] and r.orbits.basin_share[0] == 1.0


def test_early_assignment_gives_the_same_orbits_and_basin_shares():
    """The same grid run with and without early assignment: same orbits, lengths, basin shares and start
    assignments exactly; figures equal to rounding (another start's window)."""
    designs = [FIRST_OPTIMUM, PAPER_OPTIMUM_DESIGN, BASELINE_DESIGN]
    st = StudySettings.grid([20], [1, 2, 3], 0.05)
    off = evaluate_designs(designs, st, P, ride_settings=RideSettings(early_assignment=False))
    on = evaluate_designs(designs, st, P, ride_settings=RideSettings(early_assignment=True))
    np.testing.assert_array_equal(off.n_orbits, on.n_orbits)
    for name in ("design", "condition", "orbit_periods", "basin_share", "from_rest"):
        np.testing.assert_array_equal(getattr(off.orbits, name), getattr(on.orbits, name), err_msg=name)
    np.testing.assert_array_equal(off.starts.orbit, on.starts.orbit)
    for name in ride.RESULT_FIELDS:
        np.testing.assert_allclose(getattr(off.orbits, name), getattr(on.orbits, name), rtol=1e-6, atol=1e-12,
                                   err_msg=name)
    assert (on.starts.method == "assigned").sum() > len(on.starts) / 2 and not (off.starts.method == "assigned").any()


def test_study_figures_of_model_md_worst_reading():
    """MODEL.md section 7: baseline f1 3.180, f2 5429 N in both readings (one orbit per condition); the paper's
    optimum f1 18.30 on its worst steady states (its only 1 Hz orbit rides the rebound stop, RMS 9.9, 15 mm;
    chaos at 2 Hz); the first study optimum f1 12.76, f2 3977 N (+301 % / -27 % against the baseline)."""
    st = StudySettings.grid([20, 70, 120], [1, 2, 3], 0.05)
    r = evaluate_designs([BASELINE_DESIGN, PAPER_OPTIMUM_DESIGN, FIRST_OPTIMUM], st, P)
    assert np.all(r.n_orbits[0] == 1) and not r.worst_differs[0]
    assert r.f1[0] == pytest.approx(3.180, abs=0.002) and r.f2[0] == pytest.approx(5429, abs=2)
    assert r.f1[1] == pytest.approx(18.30, rel=0.01)  # a chaotic window's RMS: a few per cent
    assert r.f2[1] == pytest.approx(4905, abs=3)
    one_hz = [0, 3, 6]
    assert np.all(r.n_orbits[1, one_hz] == 1)
    assert r.rms[1, one_hz] == pytest.approx([9.9] * 3, abs=0.1)
    assert np.all(np.abs(r.rides.stop_penetration.reshape(3, 9)[1, one_hz] - 0.015) < 0.001)
    assert np.all(r.rides.orbit_periods.reshape(3, 9)[1, [1, 4, 7]] == 0)  # non-periodic at 2 Hz
    # f1 is flagged exactly when some condition's reading entry (the worst orbit) is the non-periodic one
    worst = r.reading_orbits()
    assert [r.orbits.of(i, j)[0] for i in range(3) for j in range(9)] == worst.ravel().tolist()
    nonperiodic, spread_max = r.f1_nonperiodic()
    np.testing.assert_array_equal(nonperiodic, (r.orbits.orbit_periods[worst] == 0).any(axis=1))
    assert nonperiodic.tolist() == [False, True, False]
    np.testing.assert_array_equal(spread_max, r.orbits.rms_spread[worst].max(axis=1))
    # the first optimum's design variables are rounded in MODEL.md: 0.5 % on f1
    assert r.f1[2] == pytest.approx(12.76, rel=5e-3) and r.f2[2] == pytest.approx(3977, rel=2e-3)
    assert np.all(r.n_orbits[2, one_hz] == 2) and r.worst_differs[2]


def test_basins_on_a_grid():
    out = ride.basins(FIRST_OPTIMUM, 20.0, 1.0, 0.05, P, travel_grid=[-1.0, 0.0, 0.5], velocity_grid=[0.0, 0.5])
    assert out["orbit"].shape == (3, 2) and out["status_code"].shape == (3, 2)
    assert out["w0"] == pytest.approx([P.L_RE, 0.0, P.L_JA / 2])
    stop, calm = out["orbits"]
    assert stop["rms_acceleration"] > 5 > calm["rms_acceleration"] and calm["from_rest"]
    assert out["orbit"][1, 0] == 1 and out["orbit"][1, 1] == 0  # rest: calm; the bump: the stop
    assert stop["basin_share"] + calm["basin_share"] == pytest.approx(1.0)
    assert stop["basin_share"] == pytest.approx((out["orbit"] == 0).mean())


@pytest.mark.parametrize("field, value", [("start_travel", (-1.0, 0.5)), ("start_travel", (0.0, 1.5)),
                                          ("start_velocity", (0.5,)), ("start_max_time", 0.0),
                                          ("contact_step", 0.0)])
def test_invalid_start_settings_raise_naming_the_setting(field, value):
    with pytest.raises(ValueError, match=rf"ride setting {field}="):
        RideSettings(**{field: value})


def test_invalid_orbit_reading_raises():
    with pytest.raises(ValueError, match=r"study setting orbit='best': allowed worst, from_rest"):
        StudySettings(conditions=(), orbit="best")
