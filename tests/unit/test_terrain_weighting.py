"""ISO 2631-1 Wk (MODEL.md section 9): its magnitude, its digital form, and the kernel's filtering.

Independent values: ISO 2631-1's own table of Wk (to 1 %), the analog
response against the bilinear sections at 2 kHz, and ``scipy.signal.sosfilt``
on a recorded history against the filter the kernel runs inside the ride.
"""
import numpy as np
import pytest
from scipy import signal

from pipeline.model import BASELINE_DESIGN, sun2025
from pipeline.model.terrain import road, weighting
from pipeline.model.terrain.kernel import ISU_TERRAIN, TRAJECTORY_COLUMNS
from pipeline.model.terrain.runs import TerrainSettings, terrain_cases


def test_wk_magnitude_against_iso_table():
    f = np.array(list(weighting.ISO_TABLE))
    assert weighting.wk_magnitude(f) == pytest.approx(np.array(list(weighting.ISO_TABLE.values())), rel=0.01)


def test_bilinear_sections_follow_the_analog_weighting_at_2_khz():
    sos = weighting.wk_sos(2000.0)
    assert sos.shape == (4, 6)
    f = np.geomspace(0.5, 45.0, 40)  # up to the road's highest frequency at 15 m/s
    _, h = signal.sosfreqz(sos, worN=f, fs=2000.0)
    assert np.abs(h) == pytest.approx(weighting.wk_magnitude(f), rel=0.01)


def test_rate_below_2_khz_is_refused():
    with pytest.raises(ValueError, match="below 2000 Hz"):
        weighting.wk_sos(1000.0)


def test_kernel_filter_is_sosfilt_from_t0():
    """The weighted acceleration the kernel accumulates equals sosfilt on the samples it weights."""
    s = TerrainSettings(samples_per_step=4)
    d = BASELINE_DESIGN
    cases = terrain_cases(d["L1"], d["L3"], d["Dz"], d["Dd"], d["n"], 20.0, sun2025())
    tab = road.road_table("D", 1, 10.0 * 3.0 + 1.0)
    sos = weighting.wk_sos(s.sample_rate)
    out, code = ISU_TERRAIN.trajectory(cases.P[0], cases.tables, tab.values, 10.0, tab.spacing, s.step,
                                       s.samples_per_step, 1500, sos, False)
    assert code == 0
    col = {c: i for i, c in enumerate(TRAJECTORY_COLUMNS)}
    ref = signal.sosfilt(sos, out[:, col["acc"]])
    assert np.abs(out[:, col["weighted_acc"]] - ref).max() < 1e-9 * np.abs(ref).max()
