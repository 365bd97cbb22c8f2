"""Long check (``make test-slow``): the compiled model against a tight solve_ivp run on random designs."""
import numpy as np
import pytest
from scipy.stats import qmc

from pipeline.model import sun2025
from pipeline.model import ride
from pipeline.model.ride_scipy import simulate_scipy

P = sun2025()
LO = np.array([0.35, 0.20, 0.002, 0.004, 2])
HI = np.array([0.60, 0.36, 0.006, 0.012, 5])
X = qmc.scale(qmc.LatinHypercube(d=5, rng=11).random(8), LO, HI)
X[:, 4] = np.round(X[:, 4])


@pytest.mark.slow
@pytest.mark.parametrize("i", range(len(X)))
@pytest.mark.parametrize("T, f, A", [(20.0, 1.0, 0.05), (120.0, 3.0, 0.05), (70.0, 2.0, 0.2)])
def test_random_design_matches_tight_solve_ivp(i, T, f, A):
    d = X[i]
    ours = ride.simulate_cases(ride.build_cases(*d, T, f, A, P))
    ref = simulate_scipy(d, T, f, A, P, rtol=1e-9, atol=1e-11, rms_rtol=1e-6, max_periods=600)
    if ours.status[0] != "ok" or ref["status"] != "ok":
        # both must agree that the design cannot be represented, or the reference found no orbit
        assert ours.status[0] == "ok" or ref["status"] != "ok", ours.message[0]
        pytest.skip(f"no reference value: ours {ours.status[0]} ({ours.message[0]}), reference {ref['status']}")
    assert ours.rms_acceleration[0] == pytest.approx(ref["rms_acceleration"], rel=1e-3)
