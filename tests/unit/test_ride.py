"""The compiled ride model: integrator, steady-state driver, failures.

Independent values: the closed-form steady state of a linear spring-damper
run through the same integrator and driver, a tight-tolerance solve_ivp
integration of the ISU built from the array functions, the figures of the
code before the damped stops (c_stop = 0), and the figures of MODEL.md
section 7 (an independent implementation of MODEL.md). The coexisting steady
states of a condition are tested in test_orbits.py.
"""
import numpy as np
import pytest
from numba import njit

from pipeline.model import BASELINE_DESIGN, PAPER_OPTIMUM_DESIGN, RideSettings, StudySettings, evaluate_designs, sun2025
from pipeline.model import ride
from pipeline.model.ride_scipy import simulate_scipy
from pipeline.model.damper import damper_coefficients

P = sun2025()


# -- the integrator on a linear spring-damper ------------------------------

@njit
def _linear_forces(sn, cs, xs, vs, p, tab):
    """m x'' = k (q - x) + c (q' - x'): base-excited linear oscillator (one smooth piece, regime 0)."""
    amp, om = p[ride.C_AMP], p[ride.C_OMEGA]
    w = amp * sn - xs
    wd = amp * om * cs - vs
    acc = (p[ride.C_KSTOP] * w + p[ride.C_CCOMP] * wd) / p[ride.C_MS]
    return acc, 0.0, w, 0.0, 0.0, 1.0, 0.0, ride.OK, 0, 0


LINEAR = ride.Integrator(_linear_forces)


def _linear_cases(k, c, m, f, A):
    Pm = np.zeros((1, ride.N_COLS))
    Pm[0, ride.C_KSTOP], Pm[0, ride.C_CCOMP], Pm[0, ride.C_MS] = k, c, m
    Pm[0, ride.C_AMP], Pm[0, ride.C_OMEGA] = A, 2 * np.pi * f
    Pm[0, ride.C_LJA], Pm[0, ride.C_LRE] = 1e9, -1e9
    return ride.Cases(P=Pm, tables=np.zeros((1, 2)), status=np.array(["ok"], dtype=object),
                      message=np.array([""], dtype=object), frequency=np.array([float(f)]),
                      amplitude=np.array([float(A)]))


def _closed_form_rms(k, c, m, f, A):
    om = 2 * np.pi * f
    H = (k + 1j * c * om) / (k - m * om ** 2 + 1j * c * om)  # body / road displacement
    return om ** 2 * abs(H) * A / np.sqrt(2), om ** 2 * abs(H) * A


@pytest.mark.parametrize("k, c, f", [(3.0e5, 2.0e4, 1.0), (3.0e5, 4.0e3, 2.0), (1.2e6, 1.5e4, 3.0)])
@pytest.mark.parametrize("shooting", [True, False])
def test_linear_oscillator_matches_closed_form(k, c, f, shooting):
    m, A = 3000.0, 0.05
    res = ride.simulate_cases(_linear_cases(k, c, m, f, A), RideSettings(max_step=1e-3, shooting=shooting),
                              integrator=LINEAR)
    rms, peak = _closed_form_rms(k, c, m, f, A)
    assert res.status[0] == "ok", res.message[0]
    assert res.orbit_periods[0] == 1
    assert res.rms_acceleration[0] == pytest.approx(rms, rel=1e-6)
    assert res.peak_acceleration[0] == pytest.approx(peak, rel=1e-5)  # refined between the steps


def test_integrator_is_fourth_order():
    k, c, m, f, A = 1.2e6, 1.5e4, 3000.0, 3.0, 0.05
    exact, _ = _closed_form_rms(k, c, m, f, A)
    errs = []
    for n in (40, 80):
        r = ride.simulate_cases(_linear_cases(k, c, m, f, A),
                                RideSettings(min_steps_per_period=n, max_step=1.0), integrator=LINEAR)
        errs.append(abs(r.rms_acceleration[0] / exact - 1))
    assert errs[0] / errs[1] == pytest.approx(16, rel=0.25)


# -- the ISU model against an independent solve_ivp run --------------------

CASES = [(BASELINE_DESIGN, 20.0, 3.0, 0.05), (BASELINE_DESIGN, 120.0, 1.0, 0.05),
         (PAPER_OPTIMUM_DESIGN, 70.0, 3.0, 0.05), (PAPER_OPTIMUM_DESIGN, 20.0, 1.0, 0.05)]


@pytest.mark.parametrize("design, T, f, A", CASES)
def test_rms_matches_tight_solve_ivp(design, T, f, A):
    d = [design[k] for k in ("L1", "L3", "Dz", "Dd", "n")]
    ref = simulate_scipy(d, T, f, A, P, rtol=1e-9, atol=1e-11, rms_rtol=1e-6)
    ours = ride.simulate_cases(ride.build_cases(*d, T, f, A, P))
    assert ours.status[0] == "ok"
    assert ours.rms_acceleration[0] == pytest.approx(ref["rms_acceleration"], rel=2e-4)
    assert ours.max_side_force[0] == pytest.approx(ref["max_side_force"], rel=5e-4)


@pytest.mark.parametrize("design, T, f, A", CASES + [(BASELINE_DESIGN, 20.0, 3.0, 0.2)])
def test_tighter_tolerance_and_longer_run_change_rms_below_0p1_percent(design, T, f, A):
    d = [design[k] for k in ("L1", "L3", "Dz", "Dd", "n")]
    cases = ride.build_cases(*d, T, f, A, P)
    base = ride.simulate_cases(cases)
    tight = ride.simulate_cases(cases, RideSettings(max_step=1e-3, contact_step=5e-5, state_tol=1e-9, rms_rtol=1e-6))
    longer = ride.simulate_cases(cases, RideSettings(window_orbits=12, shooting=False, max_time=600.0))
    for other in (tight, longer):
        assert other.status[0] == "ok"
        assert other.rms_acceleration[0] == pytest.approx(base.rms_acceleration[0], rel=1e-4)  # MODEL.md: < 0.1 %
        assert other.orbit_periods[0] == base.orbit_periods[0]


def test_lossless_baseline_at_0p2m_3hz_settles_on_period_two_orbit():
    """MODEL.md section 6 (revision 3, lossless stops): single-period RMS alternates 50.9 / 31.4 m/s^2."""
    out = ride.steady_trajectory(BASELINE_DESIGN, 20.0, 3.0, 0.2, P.replace(c_stop=0.0), orbits=2)
    assert out["orbit_periods"] == 2
    acc = out["history"]["acc"][:-1].reshape(4, -1)
    per = np.sort(np.sqrt((acc ** 2).mean(axis=1))[:2])
    assert per == pytest.approx([31.4, 50.9], abs=0.3)
    assert out["stop_penetration"] == pytest.approx(0.034, abs=0.002)  # hits the jounce stop by ~34 mm


# -- c_stop = 0 is the model before the damped stops ------------------------

# Figures of the code before this change (commit 5cc0f9e, lossless stops, 1 ms steps, RMS as the mean of
# the samples, peaks sampled at the steps), from rest, for the baseline then the paper's optimum at
# 20/70/120 degC x 1/2/3 Hz: RMS [m/s^2], peak |F_cs| [N], stop penetration [m].
OLD = {
    0.05: {"f1": [3.1801194725, 17.895611142], "f2": [5428.535907, 5006.776458],
           "rms": [1.038803923, 1.299554262, 2.303529045, 1.042209937, 1.299916245, 2.302718656, 1.04315589,
                   1.29977224, 2.302073325, 10.51019685, 0.709646283, 0.7418113434, 10.55689788, 0.7113081723,
                   0.7428818192, 10.58653244, 0.7117687872, 0.7431054388],
           "side": [5300.502942, 4459.033949, 5428.535907, 5297.997029, 4460.089916, 5427.696572, 5294.980612,
                    4460.672459, 5427.668205, 5006.776458, 1782.884045, 1707.078464, 5003.3088, 1781.329089,
                    1707.93924, 5002.887056, 1780.381738, 1708.38777],
           "pen": [0.0] * 9 + [0.01732931001, 0, 0, 0.01740483512, 0, 0, 0.01745987193, 0, 0]},
    0.2: {"f1": [63.151195660, 268.57003320], "f2": [31634.42348, 47367.77434],
          "rms": [13.68379594, 16.11664559, 42.29269473, 13.65268388, 15.9998917, 42.44716024, 13.63388466,
                  15.93345299, 42.52682093, 20.98865383, 75.98665549, 167.1360061, 21.08807991, 76.1162745,
                  166.9752248, 21.14483536, 76.186996, 166.886666],
          "side": [12807.24631, 15900.51334, 31634.42348, 12782.89483, 15873.10748, 31588.3777, 12770.1283,
                   15855.3136, 31557.50825, 5786.799317, 10016.64505, 47367.77434, 5785.343897, 9526.357838,
                   42253.12483, 5786.065263, 9248.577486, 39296.0922],
          "pen": [0.0188473343, 0.0, 0.03283399586, 0.01879308075, 0.0, 0.03376102557, 0.01875781598, 0.0,
                  0.03422357046, 0.03507972036, 0.06690229261, 0.1087067853, 0.03524407617, 0.066924889,
                  0.110333257, 0.03535270183, 0.06693544344, 0.1112236964]},
}
OLD_NUMERICS = RideSettings(max_step=1e-3, min_steps_per_period=200, window_orbits=5, contact_step=1.0,
                            stiff_step=1.0)


@pytest.mark.parametrize("A", [0.05, 0.2])
def test_lossless_stops_reproduce_the_figures_before_the_damping(A):
    """c_stop = 0 with the old numerical settings (no substeps on the stops) gives the old figures: RMS to
    the change of its quadrature (RK4 weights instead of the sample mean, 3e-5), the same travel, and peaks
    that only rise by the refinement between the samples (the old ones read up to 0.2 % low)."""
    st = StudySettings.grid([20, 70, 120], [1, 2, 3], A, orbit="from_rest")
    r = evaluate_designs([BASELINE_DESIGN, PAPER_OPTIMUM_DESIGN], st, P.replace(c_stop=0.0), ride_settings=OLD_NUMERICS)
    old = OLD[A]
    assert r.f1 == pytest.approx(old["f1"], rel=3e-5)
    np.testing.assert_allclose(r.rides.rms_acceleration, old["rms"], rtol=5e-5)
    np.testing.assert_allclose(r.rides.stop_penetration, old["pen"], rtol=1e-9, atol=1e-12)
    side = r.rides.max_side_force / np.array(old["side"])
    assert np.all((side >= 1 - 1e-9) & (side <= 1 + 2e-3))


def test_damped_stops_default_and_lossless_differ_only_on_the_stops():
    """The damping ramp acts only in contact: designs that stay inside their travel are unchanged."""
    st = StudySettings.grid([20], [1, 2, 3], 0.05, orbit="from_rest")
    damped = evaluate_designs([BASELINE_DESIGN], st, P)
    lossless = evaluate_designs([BASELINE_DESIGN], st, P.replace(c_stop=0.0))
    assert np.all(damped.rides.stop_penetration == 0)
    np.testing.assert_array_equal(damped.rides.rms_acceleration, lossless.rides.rms_acceleration)


def test_refined_peaks_match_a_ten_times_finer_step():
    """Issue 8 point 5: peaks between the steps. The baseline at 0.2 m, 3 Hz (on the jounce stop): the
    peak of the trajectory sampled at the steps reads low, the refined one agrees with a 10x finer run."""
    fine_settings = RideSettings(max_step=1e-3, contact_step=5e-5)
    coarse = ride.steady_trajectory(BASELINE_DESIGN, 20.0, 3.0, 0.2, P, orbits=1, record_step=RideSettings().max_step)
    fine = ride.steady_trajectory(BASELINE_DESIGN, 20.0, 3.0, 0.2, P, settings=fine_settings, orbits=1)
    for figure, column in (("max_side_force", "side_force"), ("peak_acceleration", "acc")):
        sampled = np.abs(coarse["history"][column]).max()
        err_refined = abs(coarse[figure] / fine[figure] - 1)
        err_sampled = abs(sampled / fine[figure] - 1)
        assert err_refined < 5e-4, figure  # the sampled peak of the stop impact reads 3 % low
        assert err_refined < err_sampled, figure


def test_study_figures_of_model_md_from_rest():
    """MODEL.md section 7 (revision 4, damped stops), from rest: baseline f1 3.180 / f2 5429 N; the paper's
    optimum 16.85 / 4905 N, riding the rebound stop by ~15 mm at 1 Hz (0.05 m); baseline 60.3 / 28.3 kN at 0.2 m."""
    st = StudySettings.grid([20, 70, 120], [1, 2, 3], 0.05, orbit="from_rest")
    r = evaluate_designs([BASELINE_DESIGN, PAPER_OPTIMUM_DESIGN], st, P)
    assert r.f1 == pytest.approx([3.180, 16.85], abs=0.01)
    assert r.f2 == pytest.approx([5429, 4905], abs=2)
    assert r.L2[0] == pytest.approx(0.12991, abs=1e-5)
    assert not r.feasible[0]  # L2 just under 0.13 m
    assert [v["message"] for v in r.violations(0)] == ["L2 = 0.12991 m < 0.13 m"]
    assert r.violations(0)[0]["constraint"] == "L2_min" and r.feasible[1] and r.violations(1) == []
    assert r.rms.max(axis=1)[0] < 2.4
    opt_1hz = r.rides.stop_penetration.reshape(2, 9)[1, [0, 3, 6]]
    assert np.all((opt_1hz > 0.014) & (opt_1hz < 0.016))  # rides the rebound stop at 1 Hz
    st2 = StudySettings.grid([20, 70, 120], [1, 2, 3], 0.2, orbit="from_rest")
    r2 = evaluate_designs([BASELINE_DESIGN], st2, P)
    assert r2.f1[0] == pytest.approx(60.3, abs=0.1)
    assert r2.f2[0] == pytest.approx(28.3e3, rel=2e-3)


# -- failures are results with a status and a message ----------------------

def test_arm_reaching_vertical_is_failed_with_message():
    cases = ride.build_cases(0.4, 0.23, 3e-3, 5e-3, 3, 20.0, 3.0, 0.4, P.replace(k_stop=1e5, c_stop=0.0))
    r = ride.simulate_cases(cases)
    assert r.status[0] == "failed"
    assert r.status_code[0] == ride.ARM_VERTICAL and r.reason[0] == "arm_vertical"
    assert "vertical" in r.message[0]
    assert np.isnan(r.rms_acceleration[0])


def test_cap_too_short_to_read_a_steady_state_is_failed():
    """A run that finds no periodic state within a cap shorter than the non-periodic reading (20 periods)."""
    d = [PAPER_OPTIMUM_DESIGN[k] for k in ("L1", "L3", "Dz", "Dd", "n")]
    r = ride.simulate_cases(ride.build_cases(*d, 20.0, 1.0, 0.05, P), RideSettings(max_time=3.0))
    assert r.status[0] == "failed"
    assert r.status_code[0] == ride.NO_PERIODIC and r.reason[0] == "no_periodic"
    assert "no periodic steady state" in r.message[0] and "20 periods" in r.message[0]


def test_arm_too_short_is_failed_before_simulating():
    st = StudySettings.grid([20], [1], 0.05)
    r = evaluate_designs([[0.15, 0.23, 3e-3, 5e-3, 3]], st, P)
    assert r.status[0] == "failed" and "L1 must exceed" in r.message[0]
    assert r.status_code[0] == ride.INVALID_DESIGN and r.reason[0] == "invalid_design"
    assert r.rides.status_code[0] == ride.INVALID_DESIGN
    assert np.isnan(r.f1[0]) and not r.feasible[0]


def test_arm_vertical_at_0p2m_is_one_reason_whatever_the_forcing_period():
    """Designs of the paper's space driven to the arm's vertical at A = 0.2 m (configs/paper-a020.yaml) with
    lossless stops: the messages name different forcing periods, the status code and reason are one."""
    from types import SimpleNamespace

    import pandas as pd

    from pipeline.stages import StageError
    from pipeline.stages.simulate import check_failures

    r = evaluate_designs(ARM_X, StudySettings.grid([20, 70, 120], [3], 0.2, orbit="from_rest"),
                         P.replace(c_stop=0.0))
    rides = r.rides
    failed = rides.status == "failed"
    assert failed.all()
    assert set(rides.status_code[failed]) == {ride.ARM_VERTICAL} and set(rides.reason[failed]) == {"arm_vertical"}
    assert len(set(rides.message[failed])) >= 2  # "in forcing period 2 ...", "... 4 ..."
    assert list(r.status_code) == [ride.ARM_VERTICAL] * 3 and list(r.reason) == ["arm_vertical"] * 3
    assert rides.to_dict(0)["reason"] == "arm_vertical"
    responses = pd.DataFrame({"status": r.status, "reason": r.reason, "message": r.message})
    with pytest.raises(StageError, match=r"100% of the designs failed.*most common: 3 x arm_vertical \(e\.g\. ") as e:
        check_failures(responses, SimpleNamespace(max_failed_share=0.5))
    assert str(e.value).count(" x ") == 1  # one cause, one entry


ARM_X = [[0.391, 0.225, 0.0053, 0.0071, 4], [0.372, 0.267, 0.0035, 0.0119, 5], [0.366, 0.208, 0.0039, 0.0115, 4]]


def test_damped_stops_keep_two_of_the_three_designs_in_reach_at_0p2m():
    """With the damping ramp only the first design reaches the arm's vertical from rest; on the worst reading
    its conditions still ran (some starts stay in reach) but 10-13 of 15 starts failed: it is infeasible, and
    says why."""
    st = StudySettings.grid([20, 70, 120], [3], 0.2)
    rest = evaluate_designs(ARM_X, StudySettings.grid([20, 70, 120], [3], 0.2, orbit="from_rest"), P)
    assert list(rest.status) == ["failed", "ok", "ok"] and rest.reason[0] == "arm_vertical"
    worst = evaluate_designs(ARM_X[:1], st, P)
    assert worst.status[0] == "ok" and not worst.feasible[0]
    assert np.all((worst.n_failed_starts[0] >= 8) & (worst.n_failed_starts[0] < 15))
    assert set(worst.starts.status_code[worst.starts.orbit < 0]) == {ride.ARM_VERTICAL}
    assert any(v["constraint"] == "failed_start" and "starts failed" in v["message"] for v in worst.violations(0))


def test_status_codes_are_stable_and_named():
    assert [int(s) for s in ride.Status] == list(range(len(ride.Status)))  # stored in simulations.parquet
    assert ride.REASONS == {0: "", 1: "arm_vertical", 2: "rod_open", 3: "gas_volume", 4: "gas_table",
                            5: "no_periodic", 6: "invalid_design"}
    assert list(ride.reasons(np.array([0, 5, 1]))) == ["", "no_periodic", "arm_vertical"]


def test_every_failed_simulation_has_a_message_and_every_ok_one_numbers():
    rng = np.random.default_rng(3)
    X = np.column_stack([rng.uniform(0.35, 0.6, 12), rng.uniform(0.2, 0.36, 12), rng.uniform(2e-3, 6e-3, 12),
                         rng.uniform(4e-3, 12e-3, 12), rng.integers(2, 6, 12)])
    r = evaluate_designs(X, StudySettings.grid([20], [3], 0.2, orbit="from_rest"), P.replace(k_stop=3e5)).rides
    ok = r.status == "ok"
    assert all(m for m in r.message[~ok])
    assert np.all((r.status_code == ride.OK) == ok) and all(r.reason[~ok]) and not any(r.reason[ok])
    for name in ride.RESULT_FIELDS:
        assert np.all(np.isfinite(getattr(r, name)[ok]))
        assert np.all(np.isnan(getattr(r, name)[~ok]))


def test_results_do_not_depend_on_batch_composition():
    """Worst reading, early assignment on: a design's orbits are the same alone and in a batch."""
    d = np.array([[0.4, 0.23, 3e-3, 5e-3, 3], [0.5282, 0.3498, 0.005794, 0.01196, 2], [0.45, 0.3, 4e-3, 8e-3, 4]])
    st = StudySettings.grid([20, 120], [1, 3], 0.05)
    together = evaluate_designs(d, st, P)
    alone = [evaluate_designs(d[i:i + 1], st, P) for i in range(3)]
    np.testing.assert_array_equal(together.rms, np.vstack([a.rms for a in alone]))
    np.testing.assert_array_equal(together.n_orbits, np.vstack([a.n_orbits for a in alone]))
    np.testing.assert_array_equal(together.orbits.basin_share, np.concatenate([a.orbits.basin_share for a in alone]))


# -- the kernel's trig-free kinematics against the array functions ---------

def test_crank_slider_matches_geometry_state():
    """kinematics.crank_slider (called by the kernel) against Geometry.state's inverse-trigonometric form."""
    from pipeline.model.kinematics import Geometry, crank_slider

    for L1, L3 in [(0.4, 0.23), (0.5282, 0.3498), (0.36, 0.2)]:
        g = Geometry(np.array([L1]), np.array([L3]), P)
        phi = g.beta2[0] - g.theta_ST[0]
        w = np.linspace(P.L_RE - 0.05, P.L_JA + 0.05, 101)
        st = g.state(w)
        for i, wi in enumerate(w):
            s = (wi + P.x_static) / L1
            closes, r1, tan3, G = crank_slider(s, np.sin(phi), np.cos(phi), L1, g.L2[0], L3, g.h[0])
            assert closes == st["reach"][i]
            if closes:
                assert r1 == pytest.approx(st["r1"][i], rel=1e-12)
                assert tan3 == pytest.approx(np.tan(st["theta3"][i]), rel=1e-9, abs=1e-12)
                assert G == pytest.approx(st["G"][i], rel=1e-9)


def _history_of(states, meansq):
    """A History holding the phase-0 states ``states`` (entry 0 the start) and per-period mean squares."""
    from pipeline.model.ride.columns import N_STATS, S_MEANSQ
    from pipeline.model.ride.history import History

    n = len(states) - 1
    hist = History(states[:1], 40)
    stats = np.zeros((1, n, N_STATS))
    stats[0, :, S_MEANSQ] = meansq
    hist.push(np.array([0]), states[None, 1:], stats, np.array([n]))
    return hist


def test_orbit_checks_follow_the_extrapolated_distance_of_a_geometric_approach():
    """Y_j = Y* + rho^j d: the remaining distance is rho^(c-1) |d| (scaled); converged once it is <= state_tol."""
    from pipeline.model.ride.history import orbit_checks

    settings = RideSettings()
    cases = ride.build_cases(*[[BASELINE_DESIGN[k]] for k in ("L1", "L3", "Dz", "Dd", "n")], [20.0], [1.0], [0.05],
                             sun2025())
    P = cases.P
    scale = np.array([0.05, 0.05 * 2 * np.pi])
    rho, d = 0.5, np.array([0.3, -0.2])  # scaled offset: |d| = 0.3
    for c in (12, 20, 22):
        j = np.arange(c + 1)
        states = (np.array([-0.01, 0.02]) + (rho ** j)[:, None] * d) * scale
        conv_k, near_k, near_e = orbit_checks(_history_of(states, 1.0), np.array([0]), P, settings)
        remaining = rho ** (c - 1) * 0.3
        assert conv_k[0] == (1 if remaining <= settings.state_tol else 0), c
        if conv_k[0] == 0:  # near: the residual rho^(c-1) (1 - rho) 0.3 is below the trigger and contracting
            assert near_k[0] == 1 and near_e[0] == pytest.approx(rho ** (c - 1) * (1 - rho) * 0.3, rel=1e-9)


def test_orbit_checks_find_a_period_two_orbit_and_need_the_rms_to_repeat():
    """States alternating between two points converge with k = 2, not 1; an RMS that does not repeat blocks it."""
    from pipeline.model.ride.history import orbit_checks

    settings = RideSettings()
    cases = ride.build_cases(*[[BASELINE_DESIGN[k]] for k in ("L1", "L3", "Dz", "Dd", "n")], [20.0], [3.0], [0.05],
                             sun2025())
    scale = np.array([0.05, 0.05 * 6 * np.pi])
    j = np.arange(13)
    states = np.where((j % 2 == 0)[:, None], [0.1, 0.2], [-0.1, 0.3]) * scale
    alternating = np.where(j[1:] % 2 == 0, 2.0, 1.0)
    conv_k, _, _ = orbit_checks(_history_of(states, alternating), np.array([0]), cases.P, settings)
    assert conv_k[0] == 2
    drifting = alternating * (1 + 1e-3 * j[1:])  # the RMS changes by far more than rms_rtol per orbit
    conv_k, near_k, _ = orbit_checks(_history_of(states, drifting), np.array([0]), cases.P, settings)
    assert conv_k[0] == 0 and near_k[0] == 2


def test_window_readings_repeat_check_shortest_period_and_figures():
    """The compiled window reading against its rules done by hand: a window run for k = 4 on a period-2 orbit
    reports k = 2; one whose per-period RMS drifts is not read; the figures are numpy's over the window."""
    from pipeline.model.ride.columns import N_STATS, S_MEANSQ, S_PEAKACC, S_PEN, S_SIDE, S_STOPF, S_WMAX, S_WMIN
    from pipeline.model.ride.history import figures, window_readings
    from pipeline.model.ride.results import RESULT_FIELDS

    settings = RideSettings()
    rng = np.random.default_rng(3)
    amp, omega = 0.05, 2 * np.pi
    two = np.array([[0.01, 0.02], [-0.01, 0.03]]) * [amp, amp * omega]  # the orbit's two phase-0 states
    Yend = np.tile(two, (4, 1))[None].repeat(3, axis=0)  # 8 periods: the two states alternate
    Yend[2, 1::4] += 1e-3 * amp  # third row: every other second state 1e-3 A off, so it repeats every 4, not 2
    stats = rng.uniform(0.5, 2.0, (3, 8, N_STATS))
    stats[:, :, S_WMIN] *= -1
    stats[:, :, S_MEANSQ] = np.tile([1.0, 4.0], 4)  # per-period RMS alternates 1 / 2: repeats with 2 and 4
    stats[1, :, S_MEANSQ] *= 1 + 1e-3 * np.arange(8)  # second row: drifts by 1e-3 per period
    nper, k = np.array([8, 8, 8]), np.array([4, 4, 4])
    repeats, k_min, figs = window_readings(stats, Yend, nper, k, np.full(3, amp), np.full(3, omega),
                                           settings.rms_rtol, settings.state_tol)
    assert repeats.tolist() == [True, False, True]
    assert k_min[0] == 2  # the states repeat every 2 periods
    assert k_min[2] == 4  # 1e-3 apart (scaled) after 2 periods, beyond 100 state_tol
    for r in (0, 2):  # RMS of the mean squares, the largest peaks, the travel's extremes (RESULT_FIELDS order)
        s = stats[r]
        expect = [np.sqrt(s[:, S_MEANSQ].mean()), s[:, S_PEAKACC].max(), s[:, S_SIDE].max(), s[:, S_WMIN].min(),
                  s[:, S_WMAX].max(), s[:, S_PEN].max(), s[:, S_STOPF].max()]
        np.testing.assert_allclose(figs[r], expect, rtol=1e-15)
        assert list(figures(s)) == list(RESULT_FIELDS)
        np.testing.assert_allclose(list(figures(s).values()), expect, rtol=1e-15)
    assert np.isnan(figs[1]).all()  # a window that does not repeat is not read


def test_designs_of_equal_total_orifice_area_are_one_design():
    """Eq. 31 has the orifices only as n Cz A_z: n orifices of Dz and m of Dz sqrt(n / m) damp alike, so the
    whole study (every steady state the starts reach, worst reading) gives them the same numbers to the bit
    of the coefficients. n is the paper's design variable, not an independent one of the model: the
    design space's front is that of L1, L3, n Dz^2 and Dd (README, the study)."""
    three = dict(L1=0.5846, L3=0.2009, Dz=3.4725e-3, Dd=11.6238e-3, n=3)
    two = {**three, "Dz": three["Dz"] * np.sqrt(1.5), "n": 2}
    c3, c2 = damper_coefficients(three["Dz"], three["Dd"], 3, P), damper_coefficients(two["Dz"], two["Dd"], 2, P)
    np.testing.assert_allclose(c3, c2, rtol=1e-13)
    st = StudySettings.grid([20, 120], [1, 3], 0.05, orbit="worst")
    r = evaluate_designs([three, two], st, P)
    assert np.all(r.status == "ok")
    side = r.rides.max_side_force.reshape(2, -1)
    np.testing.assert_allclose(r.rms[0], r.rms[1], rtol=1e-9)
    np.testing.assert_allclose(side[0], side[1], rtol=1e-9)
    np.testing.assert_allclose([r.f1[0], r.f2[0]], [r.f1[1], r.f2[1]], rtol=1e-9)
    np.testing.assert_array_equal(r.n_orbits[0], r.n_orbits[1])
