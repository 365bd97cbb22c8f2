"""ISO 8608 random road profiles as a seeded sum of cosines (MODEL.md section 9).

The displacement PSD is ``Gd(n) = Gd(n0) (n / n0)^-2`` (n in cycles/m, n0 =
0.1 cycles/m, waviness 2), with Gd(n0) the geometric mean of the ISO 8608
class (:data:`CLASSES`). The profile is

    z(x) = sum_i a_i cos(2 pi n_i x + phi_i),   a_i = sqrt(2 Gd(n_i) dn),

on ``N_LINES`` lines ``n_i = N_LO + i dn`` from ``N_LO`` to ``N_HI``, with the
phases drawn exactly as ``numpy.random.default_rng(seed).uniform(0, 2 pi, N)``
so anyone can rebuild a road from its class and seed.

The ride kernel reads the road from a table (:func:`road_table`): z, z' and
z'' of the exact sum at knots :func:`table_spacing` apart, computed at once by
one inverse FFT (the lines are equally spaced, so on a grid of spacing
1 / (M dn) the sum is a discrete Fourier series times one phase factor), and
interpolated between the knots by cubic Hermite polynomials (z from z and z',
z' from z' and z''; :func:`road_at`). The interpolation error is of order
(2 pi n_hi dx)^4 / 384, about 1e-8 of each line's amplitude at the default
spacing (2.7 mm), far inside MODEL.md's 1e-3 rule on the RMS of x_s''
(tests/unit/test_terrain_road.py measures both).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from numba.extending import register_jitable

#: Gd(n0) of the ISO 8608 classes, geometric mean of each class [m^3] (MODEL.md section 9).
CLASSES = {"A": 16e-6, "B": 64e-6, "C": 256e-6, "D": 1024e-6, "E": 4096e-6, "F": 16384e-6,
           "G": 65536e-6, "H": 262144e-6}
N0 = 0.1  # Reference spatial frequency of ISO 8608 [cycles/m].
WAVINESS = 2.0  # Exponent of the PSD's fall with n [-].
N_LINES = 2000  # Cosine lines of the sum (MODEL.md section 9).
N_LO = 0.011  # Lowest spatial frequency [cycles/m].
N_HI = 2.83  # Highest spatial frequency [cycles/m].
FFT_POINTS = 2 ** 18  # Knots per 1 / dn of road in the table: spacing 1 / (FFT_POINTS dn) = 2.7 mm.
CHUNK = 4096  # Points per chunk of the exact sum (memory: CHUNK x N_LINES doubles).


def check_class(road_class):
    """The class letter, upper case; ValueError naming the allowed classes otherwise."""
    c = str(road_class).strip().upper()
    if c not in CLASSES:
        raise ValueError(f"road class {road_class!r} is not an ISO 8608 class; choose from {', '.join(CLASSES)}")
    return c


def psd(n, road_class):
    """Displacement PSD Gd(n) [m^3] of an ISO 8608 class at spatial frequencies n [cycles/m]."""
    return CLASSES[check_class(road_class)] * (np.asarray(n, dtype=float) / N0) ** -WAVINESS


def lines(road_class):
    """The sum's spatial frequencies n_i [cycles/m] and amplitudes a_i [m], shape (N_LINES,) each."""
    n = N_LO + np.arange(N_LINES) * line_spacing()
    return n, np.sqrt(2.0 * psd(n, road_class) * line_spacing())


def line_spacing():
    """dn = (N_HI - N_LO) / (N_LINES - 1) [cycles/m]."""
    return (N_HI - N_LO) / (N_LINES - 1)


def phases(seed):
    """The road's random phases phi_i [rad]: ``default_rng(seed).uniform(0, 2 pi, N_LINES)`` exactly."""
    return np.random.default_rng(seed).uniform(0, 2 * np.pi, N_LINES)


def profile(x, road_class, seed):
    """The exact sum: z(x) [m] and z'(x) = dz/dx [-] at distances x [m] (any shape).

    Parameters
    ----------
    x : array_like
        Distance along the road [m].
    road_class : str
        ISO 8608 class, ``"A"`` .. ``"H"``.
    seed : int
        Seed of the phases (:func:`phases`).
    """
    x = np.asarray(x, dtype=float)
    n, a = lines(road_class)
    phi = phases(seed)
    flat = x.ravel()
    z = np.empty_like(flat)
    dz = np.empty_like(flat)
    for b in range(0, flat.size, CHUNK):
        arg = 2 * np.pi * np.outer(flat[b:b + CHUNK], n) + phi
        z[b:b + CHUNK] = np.cos(arg) @ a
        dz[b:b + CHUNK] = -np.sin(arg) @ (2 * np.pi * n * a)
    return z.reshape(x.shape), dz.reshape(x.shape)


def rms_velocity(road_class, speed):
    """The model's RMS road velocity v sqrt(sum_i (2 pi n_i a_i)^2 / 2) [m/s] at ``speed`` [m/s]."""
    n, a = lines(road_class)
    return speed * np.sqrt(np.sum((2 * np.pi * n * a) ** 2) / 2)


def table_spacing():
    """Knot spacing of :func:`road_table` [m]."""
    return 1.0 / (FFT_POINTS * line_spacing())


@dataclass(frozen=True)
class RoadTable:
    """z, z', z'' of a road at equally spaced knots from x = 0.

    Attributes
    ----------
    road_class : str
    seed : int
    spacing : float
        Knot spacing [m].
    values : ndarray, shape (n_knots, 3)
        z [m], z' [-] and z'' [1/m] at x = k * spacing.
    """

    road_class: str
    seed: int
    spacing: float
    values: np.ndarray

    @property
    def length(self):
        """Distance the table covers [m]."""
        return (len(self.values) - 1) * self.spacing


def road_table(road_class, seed, length):
    """The exact sum's z, z', z'' on knots :func:`table_spacing` apart over [0, length] [m], by inverse FFT.

    On the knots ``x_k = k dx`` with ``dx = 1 / (M dn)``, ``n_i x_k = N_LO x_k
    + i k / M``, so ``sum_i c_i exp(2 pi j n_i x_k) = exp(2 pi j N_LO x_k) M
    ifft(c)[k mod M]`` with ``c_i = a_i exp(j phi_i)`` times 1, 2 pi j n_i and
    -(2 pi n_i)^2 for z, z' and z''; the real part is the sum of cosines.
    """
    c = check_class(road_class)
    n, a = lines(c)
    amp = a * np.exp(1j * phases(seed))
    dx = table_spacing()
    k = np.arange(int(np.ceil(length / dx)) + 2)
    turn = np.exp(2j * np.pi * np.mod(N_LO * dx * k, 1.0))
    values = np.empty((k.size, 3))
    for col, factor in enumerate((np.ones(N_LINES), 2j * np.pi * n, -(2 * np.pi * n) ** 2)):
        series = np.fft.ifft(amp * factor, FFT_POINTS) * FFT_POINTS
        values[:, col] = (turn * series[k % FFT_POINTS]).real
    return RoadTable(road_class=c, seed=int(seed), spacing=dx, values=values)


@register_jitable(inline="always")
def road_at(tab, inv_dx, dx, x):
    """z [m] and z' [-] at distance x [m] off a table's rows ``tab`` (z, z', z'' per knot), cubic Hermite.

    x must lie within the table (the kernel sizes the tables to the runs).
    """
    u = x * inv_dx
    j = int(u)
    t = u - j
    t2 = t * t
    t3 = t2 * t
    h00 = 2.0 * t3 - 3.0 * t2 + 1.0
    h10 = t3 - 2.0 * t2 + t
    h01 = 3.0 * t2 - 2.0 * t3
    h11 = t3 - t2
    z = h00 * tab[j, 0] + h10 * dx * tab[j, 1] + h01 * tab[j + 1, 0] + h11 * dx * tab[j + 1, 1]
    dz = h00 * tab[j, 1] + h10 * dx * tab[j, 2] + h01 * tab[j + 1, 1] + h11 * dx * tab[j + 1, 2]
    return z, dz


@njit(cache=True)
def _interpolate(tab, dx, x):
    z = np.empty(x.size)
    dz = np.empty(x.size)
    for i in range(x.size):
        z[i], dz[i] = road_at(tab, 1.0 / dx, dx, x[i])
    return z, dz


def interpolate(table: RoadTable, x):
    """z [m] and z' [-] of ``table`` at distances x [m] (1-D, within the table), as the kernel reads them."""
    return _interpolate(table.values, table.spacing, np.ascontiguousarray(x, dtype=float))
