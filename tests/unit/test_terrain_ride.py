"""The ride on a road (MODEL.md section 9): the compiled kernel against independent values.

- a linear spring-damper driven by generated roads against the RMS that
  integrating |H(f)|^2 times the road's PSD predicts (unweighted and Wk-weighted);
- the ISU against a tight solve_ivp run (RK45, rtol 1e-9) on the exact sum of
  cosines: the road table's 1e-3 rule on the RMS of x_s'' and the step's accuracy;
- the ISU on a class A road at low speed against its statistical linearisation
  about static (stiffness from a finite difference of the static wheel-force
  curve, the orifice damper c v|v| replaced by its Gaussian-equivalent
  coefficient c sqrt(8/pi) sigma_v);
- failures (a design the linkage cannot hold, the arm reaching the vertical)
  as a status and a message per run.
"""
import numpy as np
import pytest
from numba import njit
from scipy.integrate import quad

from pipeline.model import BASELINE_DESIGN, PAPER_OPTIMUM_DESIGN, sun2025
from pipeline.model import ride
from pipeline.model.characteristics import static_curves
from pipeline.model.damper import damper_coefficients
from pipeline.model.terrain import TerrainSettings, road, simulate_roads
from pipeline.model.terrain.kernel import TerrainIntegrator
from pipeline.model.terrain.runs import run_cases
from pipeline.model.terrain.scipy_ref import simulate_road_scipy
from pipeline.model.terrain.weighting import wk_magnitude

P = sun2025()
ARGS = lambda d: [d[k] for k in ("L1", "L3", "Dz", "Dd", "n")]


@njit
def _linear_forces(q, qd, xs, vs, p, tab):
    """m x'' = k (q - x) + c (q' - x'), the road's q and q' given (one smooth piece)."""
    w = q - xs
    wd = qd - vs
    return (p[ride.C_KSTOP] * w + p[ride.C_CCOMP] * wd) / p[ride.C_MS], 0.0, w, 0.0, 0.0, 1.0, 0.0, ride.OK, 0, 0


LINEAR = TerrainIntegrator(_linear_forces)


def _linear_runs(k, c, m, speed, road_class, seeds, settings):
    """Linear runs, one per seed: rows whose law columns are k [N/m], c [N s/m], m [kg], no stops."""
    seeds = np.atleast_1d(seeds)
    Pm = np.zeros((len(seeds), ride.N_COLS))
    Pm[:, ride.C_KSTOP], Pm[:, ride.C_CCOMP], Pm[:, ride.C_MS] = k, c, m
    Pm[:, ride.C_LJA], Pm[:, ride.C_LRE] = 1e9, -1e9
    ok = np.full(len(seeds), "ok", dtype=object)
    cases = ride.Cases(P=Pm, tables=np.zeros((1, 2)), status=ok, message=np.full(len(seeds), "", dtype=object),
                       frequency=np.ones(len(seeds)), amplitude=np.ones(len(seeds)))
    return run_cases(cases, speed, road_class, seeds, settings, integrator=LINEAR)


def _spectral_rms(H, road_class, speed, weight=None):
    """sqrt of the integral of |H(f)|^2 (|Wk(f)|^2) G_q(f) over the road's band, G_q(f) = Gd(f / v) / v."""
    g = lambda f: abs(H(f)) ** 2 * road.psd(f / speed, road_class) / speed * (1 if weight is None else weight(f) ** 2)
    lo, hi = road.N_LO * speed, road.N_HI * speed
    edges = np.geomspace(lo, hi, 60)
    return np.sqrt(sum(quad(g, a, b)[0] for a, b in zip(edges[:-1], edges[1:])))


def test_linear_oscillator_on_roads_matches_the_spectral_integral():
    k, c, m, v = 3.0e5, 2.0e4, 3000.0, 10.0
    seeds = np.arange(1, 9)
    res = _linear_runs(k, c, m, v, "D", seeds, TerrainSettings(t_settle=10.0, t_window=60.0))
    assert (res.status == "ok").all()
    Ha = lambda f: (2 * np.pi * f) ** 2 * (k + 2j * np.pi * f * c) / (k - m * (2 * np.pi * f) ** 2 + 2j * np.pi * f * c)
    rms = np.sqrt(np.mean(res.rms_acceleration ** 2))  # pooled over the roads, as MODEL.md 9
    aw = np.sqrt(np.mean(res.weighted_rms_acceleration ** 2))
    # The window's mean square scatters about its expectation (~1/sqrt(B T) per road); measured 4e-4 and 3e-4.
    assert rms == pytest.approx(_spectral_rms(Ha, "D", v), rel=0.01)
    assert aw == pytest.approx(_spectral_rms(Ha, "D", v, weight=lambda f: wk_magnitude(f)[0]), rel=0.01)


@pytest.mark.parametrize("design, road_class, speed, T", [(BASELINE_DESIGN, "D", 15.0, 20.0),
                                                           (PAPER_OPTIMUM_DESIGN, "E", 10.0, 70.0)])
def test_isu_against_solve_ivp_on_the_exact_sum(design, road_class, speed, T):
    """The table (1e-3 rule) and the 2 ms step with 2 kHz samples: x_s'' RMS and a_w against RK45 at rtol 1e-9.

    The paper's optimum on class E rides its rebound stop (about 1 % of the window), where the
    contact's 0.5 ms substeps set the error (1.0e-4 on the RMS, 1.9e-4 on a_w, measured)."""
    ref = simulate_road_scipy(ARGS(design), T, speed, road_class, 1, P, 1.0, 3.0)
    got = simulate_roads(*ARGS(design), T, speed, road_class, 1, P, settings=TerrainSettings(t_settle=1.0, t_window=3.0))
    assert ref["status"] == "ok" and got.status[0] == "ok"
    tol = 1e-4 if got.stop_time_share[0] == 0 else 1e-3
    assert got.rms_acceleration[0] == pytest.approx(ref["rms_acceleration"], rel=tol)
    assert got.weighted_rms_acceleration[0] == pytest.approx(ref["weighted_rms_acceleration"], rel=tol)
    assert got.max_side_force[0] == pytest.approx(ref["max_side_force"], rel=2e-3)  # the reference's peak at 2 kHz samples


def test_isu_on_class_a_matches_its_statistical_linearisation():
    """Class A at 5 m/s (travel within +-2 cm): the RMS of x_s'' within 10 % of the linearised model on the
    same road (the equivalent-linear damper of a Gaussian velocity; compression and rebound averaged).
    Measured: the ISU 8.1 % above (its rebound-stiff damper is asymmetric 3:1 and weak at small velocities)."""
    d, v, T = BASELINE_DESIGN, 5.0, 20.0
    h = 1e-4
    c = static_curves(d, T, P, w=np.array([-h, 0.0, h]))
    k_w = (c["wheel_force"][2] - c["wheel_force"][0]) / (2 * h)  # wheel rate at static [N/m]
    G = c["motion_ratio"][1]
    c_avg = np.mean(damper_coefficients(d["Dz"], d["Dd"], d["n"], P))
    m = P.sprung_mass
    c_w = 1e3
    for _ in range(50):  # the equivalent damping depends on the RMS travel velocity it gives
        Hw = lambda f: (2j * np.pi * f) * m * (2 * np.pi * f) ** 2 / (k_w - m * (2 * np.pi * f) ** 2 + 2j * np.pi * f * c_w)
        sigma = _spectral_rms(Hw, "A", v)  # RMS of w' [m/s]
        c_w = G ** 3 * c_avg * np.sqrt(8 / np.pi) * sigma  # F_w = G F_c(G w'), F_c = c v|v|
    lin = _linear_runs(k_w, c_w, m, v, "A", 1, TerrainSettings())
    isu = simulate_roads(*ARGS(d), T, v, "A", 1, P)
    assert isu.travel_max[0] < 0.02 and isu.travel_min[0] > -0.02
    assert isu.rms_acceleration[0] == pytest.approx(lin.rms_acceleration[0], rel=0.10)


def test_failures_are_a_status_and_a_message_per_run():
    s = TerrainSettings(t_settle=2.0, t_window=3.0)
    r = simulate_roads([0.2, 0.4], [0.23, 0.23], 3e-3, 5e-3, 3, 20.0, [5.0, 20.0], ["A", "H"], 1, P, settings=s)
    assert list(r.status) == ["failed", "failed"]
    assert list(r.reason) == ["invalid_design", "arm_vertical"]
    assert "L1 must exceed" in r.message[0] and "vertical" in r.message[1]
    assert np.isnan(r.weighted_rms_acceleration).all()


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="sample_rate"):
        TerrainSettings(sample_rate=1000.0)
    with pytest.raises(ValueError, match="samples_per_step"):
        TerrainSettings(samples_per_step=6)
    with pytest.raises(ValueError, match="speed"):
        simulate_roads(*ARGS(BASELINE_DESIGN), 20.0, 0.0, "D", 1, P)
