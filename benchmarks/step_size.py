"""Error of the ride figures against the RK4 step, stops included: the study behind RideSettings' step.

For a set of designs (the baseline, the paper's optimum, the first study run's
optimum and LHS designs of the paper's bounds) x conditions (1, 2, 3 Hz at
0.05 m, and the baseline at 0.2 m, 3 Hz, which rides the jounce stop) x starts
(rest, a bump (0, +0.5 m/s), full rebound at rest), runs each simulation with a
fixed RK4 step (min_steps_per_period lowered so the step alone sets the
resolution) and compares its RMS and peaks with a tight reference run (a
0.125 ms step, tight convergence tolerances) that reached the same orbit.
Prints, per step, the largest relative RMS, peak-acceleration and
side-force error and the number of steady states that changed orbit or became
non-periodic.

    .venv/bin/python benchmarks/step_size.py [--steps 0.5,1,2,3,4,5] [--designs 5]
"""
from __future__ import annotations

import argparse
import dataclasses

import numpy as np
from scipy.stats import qmc

from pipeline.model import BASELINE_DESIGN, DESIGN_VARIABLES, PAPER_OPTIMUM_DESIGN, RideSettings, sun2025
from pipeline.model import ride

FIRST_RUN_OPTIMUM = {"L1": 0.594, "L3": 0.360, "Dz": 3.23e-3, "Dd": 8.66e-3, "n": 4}  # MODEL.md section 6.1
LOWER = np.array([0.35, 0.20, 0.002, 0.004, 2])  # configs/paper.yaml design space
UPPER = np.array([0.60, 0.36, 0.006, 0.012, 5])
REFERENCE = RideSettings(max_step=1.25e-4, min_steps_per_period=8, state_tol=1e-9, rms_rtol=1e-6)
STARTS = ((0.0, 0.0), (0.0, 0.5), (-0.12, 0.0))  # (w0 [m], x_s'(0) [m/s])
FIGURES = ("rms_acceleration", "peak_acceleration", "max_side_force")


def cases(n_random, params):
    """Rows (design, T, f, A, start) of the study."""
    designs = [BASELINE_DESIGN, PAPER_OPTIMUM_DESIGN, FIRST_RUN_OPTIMUM]
    X = qmc.scale(qmc.LatinHypercube(d=5, rng=7).random(n_random), LOWER, UPPER)
    X[:, 4] = np.round(X[:, 4])
    designs += [dict(zip(DESIGN_VARIABLES, x)) for x in X]
    rows = [(d, 20.0, f, 0.05, s) for d in designs for f in (1.0, 2.0, 3.0) for s in STARTS]
    rows += [(BASELINE_DESIGN, 20.0, 3.0, 0.2, s) for s in STARTS]
    return rows


def run(rows, settings, params):
    """RideResult of every row with ``settings`` (each start capped at start_max_time)."""
    d = {k: np.array([r[0][k] for r in rows], dtype=float) for k in DESIGN_VARIABLES}
    c = ride.build_cases(d["L1"], d["L3"], d["Dz"], d["Dd"], d["n"], [r[1] for r in rows], [r[2] for r in rows],
                         [r[3] for r in rows], params)
    y0 = np.array([[-r[4][0], r[4][1]] for r in rows])
    res, states = ride.steady_states(c, settings, y0=y0, max_time=settings.start_max_time)
    return res, states, c


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", default="0.5,1,2,2.5,3,4,5", help="RK4 steps to test [ms]")
    ap.add_argument("--designs", type=int, default=5, help="LHS designs besides the three named ones")
    ap.add_argument("--contact-step", type=float, default=RideSettings().contact_step * 1e3,
                    help="largest substep on a stop's damping ramp and across a kink [ms]")
    ap.add_argument("--stiff-step", type=float, default=RideSettings().stiff_step * 1e3,
                    help="largest substep on a stop past its ramp [ms]")
    args = ap.parse_args()
    params = sun2025()
    rows = cases(args.designs, params)
    ref, ref_states, c = run(rows, REFERENCE, params)
    periodic = (ref.status == "ok") & (ref.orbit_periods > 0)
    scale = np.column_stack([c.amplitude, c.amplitude * 2 * np.pi * c.frequency])
    print(f"{len(rows)} simulations, {periodic.sum()} periodic in the reference "
          f"({(ref.orbit_periods[periodic] > 1).sum()} of more than one period, "
          f"{(np.nan_to_num(ref.stop_penetration[periodic]) > 0).sum()} on a stop)")
    print(f"{'step [ms]':>10} {'RMS err':>10} {'peak acc err':>13} {'side err':>10} {'orbit changed':>14}")
    for h in (float(x) for x in args.steps.split(",")):
        res, _, _ = run(rows, dataclasses.replace(RideSettings(), max_step=h * 1e-3, min_steps_per_period=8, contact_step=args.contact_step * 1e-3,
                                                stiff_step=args.stiff_step * 1e-3), params)
        same = periodic & (res.status == "ok") & (res.orbit_periods == ref.orbit_periods)
        with np.errstate(invalid="ignore"):  # NaN beyond each orbit's k states
            dist = np.nanmin((np.abs(res.periodic_state[:, None] - ref_states) / scale[:, None]).max(axis=2), axis=1)
        same &= dist <= ride.SAME_ORBIT_TOL * 10
        errs = [np.max(np.abs(getattr(res, f)[same] / getattr(ref, f)[same] - 1)) for f in FIGURES]
        print(f"{h:10.2f} {errs[0]:10.2e} {errs[1]:13.2e} {errs[2]:10.2e} {int((periodic & ~same).sum()):14d}")


if __name__ == "__main__":
    main()
