"""ISO 8608 roads (MODEL.md section 9): the seeded sum of cosines, its PSD and its table.

Independent values: ISO 8608's class PSD (Welch's estimate of a long
generated profile within 10 % per octave band), MODEL.md 9's RMS road
velocity (class D at 10 m/s: 0.34 m/s), numpy's draw for the phases, and the
exact sum of cosines evaluated directly against the FFT-built table.
"""
import numpy as np
import pytest
from scipy import signal

from pipeline.model.terrain import road


def test_classes_step_by_four_from_a():
    g = [road.CLASSES[c] for c in "ABCDEFGH"]
    assert g[0] == pytest.approx(16e-6)
    assert np.allclose(np.diff(np.log(g)), np.log(4.0))
    assert road.check_class("d") == "D"
    with pytest.raises(ValueError, match="choose from A, B, C, D, E, F, G, H"):
        road.check_class("Z")


def test_phases_are_numpys_draw_and_lines_span_the_band():
    assert np.array_equal(road.phases(7), np.random.default_rng(7).uniform(0, 2 * np.pi, 2000))
    n, a = road.lines("C")
    assert n[0] == pytest.approx(0.011) and n[-1] == pytest.approx(2.83) and n.size == 2000
    assert a[0] == pytest.approx(np.sqrt(2 * 256e-6 * (0.011 / 0.1) ** -2 * (2.83 - 0.011) / 1999))


def test_rms_road_velocity_of_model_md():
    assert road.rms_velocity("D", 10.0) == pytest.approx(0.34, abs=0.005)


def test_profile_psd_follows_iso_8608_per_octave():
    """Welch over 20 km of class C (the profile repeats after 1/dn = 709 m; welch's segments are shorter)."""
    dx = 0.05
    x = np.arange(0, 20000.0, dx)
    z = road.interpolate(road.road_table("C", 3, x[-1]), x)[0]
    f, P = signal.welch(z, fs=1 / dx, nperseg=2 ** 13)
    for lo in (0.02, 0.04, 0.08, 0.16, 0.32, 0.64, 1.28):
        band = (f >= lo) & (f < 2 * lo)
        measured = np.trapezoid(P[band], f[band])
        expected = np.trapezoid(road.psd(f[band], "C"), f[band])
        assert measured == pytest.approx(expected, rel=0.10), lo


def test_table_reads_the_exact_sum():
    """The FFT table is the sum of cosines at its knots (1e-12) and its Hermite reading between them
    (1e-7 of the profile's scale): far inside MODEL.md's 1e-3 rule, checked on x_s'' in test_terrain_ride."""
    tab = road.road_table("D", 1, 1200.0)
    knots = np.arange(0, len(tab.values), 9973)
    z, dz = road.profile(knots * tab.spacing, "D", 1)
    assert np.abs(tab.values[knots, 0] - z).max() < 1e-12
    assert np.abs(tab.values[knots, 1] - dz).max() < 1e-10
    x = np.random.default_rng(0).uniform(0, 1200.0, 4000)
    z, dz = road.profile(x, "D", 1)
    zi, dzi = road.interpolate(tab, x)
    assert np.abs(zi - z).max() < 1e-7 * z.std()
    assert np.abs(dzi - dz).max() < 1e-7 * dz.std()
