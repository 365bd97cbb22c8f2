"""ISO 2631-1 frequency weighting Wk (vertical, seated) for the weighted RMS a_w (MODEL.md section 9).

Wk (ISO 2631-1 Annex A) is the product of a band limit (2nd-order
Butterworth high-pass at f1 = 0.4 Hz and low-pass at f2 = 100 Hz), the
acceleration-velocity transition ``H_t(s) = (1 + s/w3) / (1 + s/(Q4 w4) +
(s/w4)^2)`` and the upward step ``H_s(s) = (s^2 + s w5/Q5 + w5^2) / (s^2 + s
w6/Q6 + w6^2)``. It is built here as an analog zero-pole-gain system with
SciPy (``butter(analog=True)`` for the band limit, the roots of the other
two's polynomials) and made digital by ``bilinear_zpk`` at the ride's sampling
rate, in second-order sections (``zpk2sos``): the polynomial form of the
eighth-order filter is numerically unstable at these rates. The ride kernel
runs the sections causally from t = 0 on the body acceleration at every step
(the recursion of ``scipy.signal.sosfilt``, transposed direct form II), so a_w
costs no stored time history; tests/unit/test_terrain_weighting.py checks that
it equals ``sosfilt`` on a recorded history.
"""
from __future__ import annotations

import numpy as np
from numba.extending import register_jitable
from scipy import signal

F1, F2 = 0.4, 100.0  # Band limit: high-pass and low-pass corner frequencies [Hz].
F3, F4, Q4 = 12.5, 12.5, 0.63  # Acceleration-velocity transition [Hz, Hz, -].
F5, Q5, F6, Q6 = 2.37, 0.91, 3.35, 0.91  # Upward step [Hz, -, Hz, -].
MIN_RATE = 2000.0  # Lowest sampling rate of the bilinear filter [Hz] (at 1 kHz the warping moves a_w by ~0.7 %).
SECTION_COLUMNS = 6  # b0, b1, b2, a0, a1, a2 of a second-order section (scipy's sos layout).

#: ISO 2631-1's own Wk magnitudes at these frequencies (MODEL.md section 9), to 1 %.
ISO_TABLE = {0.5: 0.418, 1.0: 0.482, 2.0: 0.531, 4.0: 0.967, 6.3: 1.054, 8.0: 1.036, 16.0: 0.768, 31.5: 0.405}


def wk_zpk():
    """Wk as an analog system: zeros, poles [rad/s] and gain (s-domain)."""
    w = lambda f: 2.0 * np.pi * f
    z_hp, p_hp, k_hp = signal.butter(2, w(F1), "highpass", analog=True, output="zpk")
    z_lp, p_lp, k_lp = signal.butter(2, w(F2), "lowpass", analog=True, output="zpk")
    w3, w4 = w(F3), w(F4)
    p_t = np.roots([1.0, w4 / Q4, w4 ** 2])  # H_t = (w4^2 / w3) (s + w3) / (s^2 + s w4/Q4 + w4^2)
    z_s = np.roots([1.0, w(F5) / Q5, w(F5) ** 2])
    p_s = np.roots([1.0, w(F6) / Q6, w(F6) ** 2])
    z = np.concatenate([z_hp, z_lp, [-w3], z_s])
    p = np.concatenate([p_hp, p_lp, p_t, p_s])
    return z, p, k_hp * k_lp * w4 ** 2 / w3


def wk_magnitude(f):
    """|Wk| of the analog weighting at frequencies f [Hz]."""
    z, p, k = wk_zpk()
    _, h = signal.freqs_zpk(z, p, k, worN=2.0 * np.pi * np.atleast_1d(np.asarray(f, dtype=float)))
    return np.abs(h)


def wk_sos(rate):
    """Wk made digital by the bilinear transform at ``rate`` [Hz], second-order sections (n_sections, 6).

    Raises ValueError below :data:`MIN_RATE`.
    """
    if not rate >= MIN_RATE * (1 - 1e-9):
        raise ValueError(f"Wk sampling rate {rate:g} Hz is below {MIN_RATE:g} Hz (MODEL.md 9): use a ride step "
                         f"of at most {1 / MIN_RATE:g} s")
    z, p, k = wk_zpk()
    zd, pd, kd = signal.bilinear_zpk(z, p, k, rate)
    return signal.zpk2sos(zd, pd, kd)


@register_jitable  # a call: inlined, its loop trips numba's SSA check (NumbaIRAssumptionWarning)
def sos_sample(sos, zi, x):
    """One sample x through the sections ``sos`` (n, 6) with states ``zi`` (n, 2), updated; returns the output.

    The transposed direct form II of ``scipy.signal.sosfilt`` (a0 = 1).
    """
    u = x
    for s in range(sos.shape[0]):
        y = sos[s, 0] * u + zi[s, 0]
        zi[s, 0] = sos[s, 1] * u - sos[s, 4] * y + zi[s, 1]
        zi[s, 1] = sos[s, 2] * u - sos[s, 5] * y
        u = y
    return u
