"""The trajectories stage: long tables and a JSON summary that give the report back exactly the
runs of the full model (through the files' formats), a failed run kept as data, and the chosen
optimum's basins (which start reaches which steady state)."""
import io
import json

import numpy as np
import pandas as pd
import pytest

from pipeline.problems import problem_of
from pipeline.config import parse_config
from pipeline.model.characteristics import static_curves
from pipeline.model.parameters import BASELINE_DESIGN
from pipeline.model.ride import steady_trajectory
from pipeline.stages import StageError
from pipeline.problems.isu.trajectories import BASIN_COLUMNS, BASIN_TRAVEL, BASIN_VELOCITY, HISTORY_COLUMNS, as_runs, \
    basins_frame
from pipeline.stages.trajectories import run

FAILING_AMPLITUDE = 2.0  # [m]: at 3 Hz the baseline's arm passes the vertical, the damped stops notwithstanding


# The optimum of the study's first full run (MODEL.md 6.1): at 20 degC, 1 Hz, 0.05 m a calm orbit from rest
# (RMS 1.13 m/s^2) and an orbit riding the rebound stop (RMS 7.73, 11 mm) from the bump start (w0 0, v0 +0.5).
FIRST_OPTIMUM = {"L1": 0.594, "L3": 0.360, "Dz": 0.00323, "Dd": 0.00866, "n": 4}


def _stage(optimum=BASELINE_DESIGN, **section):
    cfg = parse_config({"run": {"name": "t"}, "trajectories": {"temperatures_C": [20.0], **section}})
    ctx = problem_of(cfg)
    return run({"optimum.json": {"design": optimum}}, cfg.trajectories, ctx), ctx


def _through_files(out):
    """The outputs written and read back as the run folder holds them (Parquet, strict JSON)."""
    tables = {k: pd.read_parquet(io.BytesIO(v.to_parquet(index=False))) for k, v in out.items()
              if k.endswith(".parquet")}
    summary = json.loads(json.dumps(out["trajectories.json"], allow_nan=False))
    return as_runs(tables["trajectories.parquet"], tables["static_curves.parquet"], summary)


@pytest.fixture(scope="module")
def paper_sinusoid():
    return _stage(amplitude_m=0.2, frequency_Hz=3.0)


def test_outputs_are_long_tables(paper_sinusoid):
    out, _ = paper_sinusoid
    assert set(out) == {"trajectories.parquet", "static_curves.parquet", "trajectories.json", "basins.parquet",
                        "companion.csv"}
    traj = out["trajectories.parquet"]
    assert list(traj.columns) == ["run", "temperature_C", *HISTORY_COLUMNS]
    assert set(traj["run"]) == {"sweep", "study"} and set(traj["temperature_C"]) == {20.0}
    assert [(r["run"], r["status"]) for r in out["trajectories.json"]["runs"]] == [("sweep", "ok"), ("study", "ok")]


def test_the_files_give_back_the_full_model_runs(paper_sinusoid):
    out, ctx = paper_sinusoid
    runs = _through_files(out)
    direct = steady_trajectory(BASELINE_DESIGN, 20.0, 3.0, 0.2, ctx.params, ctx.eos, ctx.ride)
    got = runs["sweep"][20.0]
    for key in ("rms_acceleration", "peak_acceleration", "max_side_force", "stop_penetration", "orbit_periods"):
        assert got[key] == direct[key], key
    for key in HISTORY_COLUMNS:
        np.testing.assert_array_equal(got["history"][key], direct["history"][key])
    assert (runs["sweep_amplitude"], runs["sweep_frequency"]) == (0.2, 3.0)
    assert runs["study_amplitude"] == ctx.config.study.amplitude_m
    curves = static_curves(BASELINE_DESIGN, 20.0, ctx.params, eos=ctx.eos)
    np.testing.assert_array_equal(runs["curves"][20.0]["wheel_force"], curves["wheel_force"])
    np.testing.assert_array_equal(runs["curves"][20.0]["gas_pressure"]["reference"], curves["gas_pressure"]["reference"])


def test_a_failed_run_is_data():
    out, _ = _stage(amplitude_m=FAILING_AMPLITUDE, frequency_Hz=3.0)
    sweep = next(r for r in out["trajectories.json"]["runs"] if r["run"] == "sweep")
    assert sweep["status"] == "failed" and sweep["reason"] == "arm_vertical"
    assert sweep["rms_acceleration"] is None  # strict JSON: no NaN
    assert not (out["trajectories.parquet"]["run"] == "sweep").any()
    runs = _through_files(out)
    assert runs["sweep"][20.0]["history"] is None and np.isnan(runs["sweep"][20.0]["rms_acceleration"])
    assert runs["study"][20.0]["history"] is not None


def test_the_basins_artifact_covers_the_grid(paper_sinusoid):
    out, ctx = paper_sinusoid
    b = out["basins.parquet"]
    assert list(b.columns) == list(BASIN_COLUMNS) and len(b) == len(BASIN_TRAVEL) * len(BASIN_VELOCITY)
    assert set(b["travel_fraction"]) >= {-1.0, -0.5, 0.0, 0.25, 0.5}  # the study's starts are on the finer grid
    assert set(b["v0"]) >= {-0.5, 0.0, 0.5}
    assert (b["frequency_Hz"] == 1.0).all() and (b["amplitude_m"] == ctx.config.study.amplitude_m).all()
    assert out["trajectories.json"]["basins"]["design"] == BASELINE_DESIGN
    # the baseline has one steady state at 1 Hz (MODEL.md section 7): every start reaches it
    assert (b["orbit"] == 0).all() and (b["basin_share"] == 1.0).all() and b["from_rest"].all()


def test_basins_of_a_design_with_two_orbits_on_a_tiny_grid():
    ctx = problem_of(parse_config({"run": {"name": "t"}}))
    travel, velocity = (-1.0, 0.0, 0.5), (0.0, 0.5)
    b = basins_frame(FIRST_OPTIMUM, 20.0, 1.0, 0.05, ctx, travel=travel, velocity=velocity)
    assert len(b) == 6 and (b["status_code"] == 0).all()
    # w0 from the fractions: L_RE = -0.12 m, 0, L_JA / 2 = 0.1815 m; x_s(0) = -w0
    np.testing.assert_allclose(sorted(set(b["w0"])), [-0.12, 0.0, 0.1815])
    start = b.set_index(["travel_fraction", "v0"])
    rest, bump = start.loc[(0.0, 0.0)], start.loc[(0.0, 0.5)]
    assert rest["from_rest"] and rest["rms_acceleration"] == pytest.approx(1.13, abs=0.01)
    assert rest["stop_penetration"] == 0.0
    assert not bump["from_rest"] and bump["rms_acceleration"] == pytest.approx(7.73, rel=0.01)
    assert bump["travel_min"] < ctx.params.L_RE  # it rides the rebound stop
    assert bump["orbit"] == 0 and rest["orbit"] == 1  # largest RMS first
    for k, rows in b.groupby("orbit"):  # an orbit's basin share is its share of this grid
        assert (rows["basin_share"] == len(rows) / len(b)).all()
    # the same starts in the study's grid (which holds these six) reach the same orbits
    from pipeline.model.study import StudySettings, evaluate_designs

    res = evaluate_designs([FIRST_OPTIMUM], StudySettings.grid([20.0], [1.0], 0.05), ctx.params, ctx.eos, ctx.ride)
    s = res.starts
    for _, row in b.iterrows():
        i = np.flatnonzero(np.isclose(s.w0, row["w0"]) & np.isclose(s.v0, row["v0"]))[0]
        assert res.orbits.rms_acceleration[s.orbit[i]] == pytest.approx(row["rms_acceleration"], rel=1e-3)


def test_the_basins_need_the_optimum():
    cfg = parse_config({"run": {"name": "t"}})
    with pytest.raises(StageError, match="optimum.json .* rerun `make optimize`"):
        run({"optimum.json": {"f1_pred": 1.0}}, cfg.trajectories, problem_of(cfg))
