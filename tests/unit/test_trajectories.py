"""The trajectories stage: long tables and a JSON summary that give the report back exactly the
runs of the full model (through the files' formats), and a failed run kept as data."""
import io
import json

import numpy as np
import pandas as pd
import pytest

from pipeline.config import ModelContext, parse_config
from pipeline.model.characteristics import static_curves
from pipeline.model.parameters import BASELINE_DESIGN
from pipeline.model.ride import steady_trajectory
from pipeline.stages.trajectories import HISTORY_COLUMNS, as_runs, run

FAILING_AMPLITUDE = 1.0  # [m]: the baseline's arm passes the vertical (the wheel travel exceeds L1)


def _stage(**section):
    cfg = parse_config({"run": {"name": "t"}, "trajectories": {"temperatures_C": [20.0], **section}})
    ctx = ModelContext(cfg)
    return run({}, cfg.trajectories, ctx), ctx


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
    assert set(out) == {"trajectories.parquet", "static_curves.parquet", "trajectories.json"}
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
