"""The sample and simulate stages on the smoke config, with the real model:
resume after kill -9, determinism, bad configs and damaged artifacts, the dask backend."""
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

from pipeline.config import ModelContext, load_config, parse_config
from pipeline.model.study import evaluate_designs
from pipeline.runner import run_stage
from pipeline.study_tables import SIM_COLUMNS, study_frames

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SMOKE = os.path.join(ROOT, "configs", "smoke.yaml")


def _cfg(tmp, *extra):
    return load_config(SMOKE, overrides=[f"run.data_dir={tmp}", *extra])


def _isu(*args, **kw):
    return subprocess.Popen([sys.executable, "-m", "pipeline.cli", *args], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


@pytest.fixture(scope="module")
def reference_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("ref")
    cfg = _cfg(tmp)
    run_stage("sample", cfg, log=lambda s: None)
    run_stage("simulate", cfg, log=lambda s: None)
    return cfg, tmp / "smoke"


def test_simulate_artifacts_have_their_columns(reference_run):
    cfg, path = reference_run
    sims = pd.read_parquet(path / "simulations.parquet")
    resp = pd.read_parquet(path / "responses.parquet")
    assert len(resp) == cfg.sample.n_samples
    # a row per design x condition x orbit: every design x condition at least once
    assert len(sims[["sample_id", "condition_id"]].drop_duplicates()) == cfg.sample.n_samples * 2 <= len(sims)
    for col in ("sample_id", "condition_id", "orbit_id", "status", "message", "rms_acceleration", "peak_acceleration",
                "max_side_force", "travel_min", "travel_max", "stop_penetration", "orbit_periods", "basin_share",
                "from_rest", "settle_time"):
        assert col in sims.columns
    for col in ("sample_id", "L1", "L3", "Dz", "Dd", "n", "L2", "f1", "f2", "max_rms", "rms_T20_f2",
                "rms_T120_f2", "side_T20_f2", "stop_T20_f2", "n_orbits_T20_f2", "feasible", "status",
                "worst_differs", "n_failed_starts", "f1_nonperiodic", "f1_rms_spread_max"):
        assert col in resp.columns
    ok = resp["status"] == "ok"
    # f1 recomputed from the per-condition values (population deviation, lambda 3)
    r = resp.loc[ok, ["rms_T20_f2", "rms_T120_f2"]].to_numpy()
    assert resp.loc[ok, "f1"].to_numpy() == pytest.approx(r.mean(axis=1) + 3 * r.std(axis=1), rel=1e-12)
    assert (resp["n"].isin([2, 3, 4, 5])).all()
    counts = resp["n"].value_counts()
    assert counts.max() - counts.min() <= 1  # every integer level covered evenly
    manifest = (path / "manifest.json").read_text()
    assert "responses.parquet" in manifest and "numpy" in manifest


def test_one_row_per_orbit_and_the_responses_agree_with_them(reference_run):
    cfg, path = reference_run
    sims = pd.read_parquet(path / "simulations.parquet")
    resp = pd.read_parquet(path / "responses.parquet").set_index("sample_id")
    assert list(sims.columns) == SIM_COLUMNS
    several = 0
    for (sid, j), c in sims.groupby(["sample_id", "condition_id"]):
        d, label = resp.loc[sid], f"T{c['temperature_C'].iloc[0]:g}_f{c['frequency_Hz'].iloc[0]:g}"
        assert list(c["orbit_id"]) == list(range(len(c)))  # ranked by RMS, the worst first
        assert (np.diff(c["rms_acceleration"].to_numpy()) < 0).all()
        assert d[f"n_orbits_{label}"] == len(c) and d[f"rms_{label}"] == c["rms_acceleration"].iloc[0]
        assert d[f"side_{label}"] == c["max_side_force"].max()  # every orbit
        assert d[f"stop_{label}"] == (c["stop_penetration"].iloc[0] > 0)  # the worst orbit rides a stop
        if d["n_failed_starts"] == 0:  # no start fails at 0.05 m here: the basins cover the 15 starts
            assert c["from_rest"].sum() == 1 and c["basin_share"].sum() == pytest.approx(1.0)
        periodic = c["orbit_periods"] > 0  # one window of a converged orbit; the non-periodic entry one per start
        assert (c.loc[periodic, "rms_spread"] == 0.0).all() and (c.loc[periodic, "n_windows"] == 1).all()
        chaos = c.loc[~periodic]
        assert (chaos["n_windows"] == (chaos["basin_share"] * 15).round()).all() and chaos["rms_spread"].ge(0).all()
        several += len(c) > 1
    assert several > 0  # the smoke sample has designs with a hidden orbit at 2 Hz
    # worst_differs: the worst orbit's RMS is not the one from rest in some condition
    rest = sims[sims["from_rest"]].set_index(["sample_id", "condition_id"])["rms_acceleration"]
    worst = sims[sims["orbit_id"] == 0].set_index(["sample_id", "condition_id"])["rms_acceleration"]
    differs = (np.abs(worst - rest.reindex(worst.index)) > 1e-3 * worst).groupby(level=0).any()
    pd.testing.assert_series_equal(differs, resp["worst_differs"], check_names=False)
    # f1_nonperiodic: some condition's worst orbit (the RMS in f1) is the non-periodic entry
    worst = sims[sims["orbit_id"] == 0].groupby("sample_id")
    pd.testing.assert_series_equal(worst["orbit_periods"].apply(lambda k: (k == 0).any()), resp["f1_nonperiodic"],
                                   check_names=False)
    pd.testing.assert_series_equal(worst["rms_spread"].max(), resp["f1_rms_spread_max"], check_names=False)


def test_a_chaotic_condition_is_flagged_in_the_frames():
    """The paper's optimum at 2 Hz (MODEL.md 6.1): its worst steady state is the non-periodic entry of 9 starts,
    so f1 rests on a chaotic window's RMS in the worst reading; from rest it reaches a calm orbit."""
    from pipeline.model import PAPER_OPTIMUM_DESIGN

    for orbit, flagged in (("worst", True), ("from_rest", False)):
        ctx = ModelContext(parse_config({"study": {"temperatures_C": [20], "frequencies_Hz": [2], "orbit": orbit}}))
        result = evaluate_designs([PAPER_OPTIMUM_DESIGN], ctx.study, ctx.params, eos=ctx.eos, ride_settings=ctx.ride)
        sims, resp = study_frames(result, ctx, [3])
        (d,) = resp.to_dict("records")
        entry = sims.iloc[0]  # the worst orbit; from rest the one orbit
        assert d["f1_nonperiodic"] == flagged and (entry["orbit_periods"] == 0) == flagged
        assert d["f1_rms_spread_max"] == entry["rms_spread"] and (entry["rms_spread"] > 0) == flagged
        assert entry["n_windows"] == (9 if flagged else 1)


# A soft short-armed design at 0.2 m, 2 Hz, 20 degC: 8 of its 15 starts (the start from rest among them) take
# the arm to the vertical; the other 7 reach one orbit. An arm too short for the travel fails every start.
BREAKS = {"L1": 0.3561, "L3": 0.3078, "Dz": 0.0057, "Dd": 0.0106, "n": 5}
TOO_SHORT = {"L1": 0.15, "L3": 0.23, "Dz": 0.003, "Dd": 0.005, "n": 3}


def test_failed_starts_and_failed_conditions_in_the_frames():
    ctx = ModelContext(parse_config({"study": {"temperatures_C": [20], "frequencies_Hz": [2], "amplitude_m": 0.2}}))
    result = evaluate_designs([BREAKS, TOO_SHORT], ctx.study, ctx.params, eos=ctx.eos, ride_settings=ctx.ride)
    sims, resp = study_frames(result, ctx, [7, 8])
    breaks, short = sims[sims["sample_id"] == 7], sims[sims["sample_id"] == 8]
    assert (breaks["status"] == "ok").all() and len(breaks) == 1
    # the basin shares sum to 1 minus the failed share, and no row is the rest start's (it failed)
    assert breaks["basin_share"].sum() == pytest.approx(1 - 8 / 15) and not breaks["from_rest"].any()
    assert resp.set_index("sample_id").loc[7, "n_failed_starts"] == 8
    assert not resp.set_index("sample_id").loc[7, "feasible"]  # a bump can break it
    # every start failed: one row, no orbit, the reason kept
    (row,) = short.to_dict("records")
    assert row["status"] == "failed" and row["orbit_id"] == -1 and row["reason"] == "invalid_design"
    assert np.isnan(row["rms_acceleration"]) and row["message"]
    assert np.isnan(row["rms_spread"]) and row["n_windows"] == 0  # no window read
    assert resp.set_index("sample_id").loc[7, "f1_rms_spread_max"] == 0.0  # its one orbit is periodic


def test_same_config_gives_identical_samples_and_responses(reference_run, tmp_path):
    cfg = _cfg(tmp_path, "simulate.batch_size=3", "simulate.n_jobs=1")
    run_stage("sample", cfg, log=lambda s: None)
    run_stage("simulate", cfg, log=lambda s: None)
    _, ref = reference_run
    for name in ("samples.parquet", "responses.parquet"):
        pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "smoke" / name), pd.read_parquet(ref / name))


def test_resume_after_kill_gives_the_uninterrupted_result(reference_run, tmp_path):
    over = [f"run.data_dir={tmp_path}", "simulate.batch_size=5", "simulate.n_jobs=1"]
    sets = [a for o in over for a in ("--set", o)]
    assert _isu("sample", "--config", SMOKE, *sets).communicate(timeout=120) is not None
    proc = _isu("simulate", "--config", SMOKE, *sets, start_new_session=True)
    batch_root = tmp_path / "smoke" / "simulate_batches"
    deadline = time.time() + 120
    killed = False
    while time.time() < deadline and proc.poll() is None:
        done = list(batch_root.glob("*/resp_*.parquet")) if batch_root.exists() else []
        if len(done) >= 2:
            os.killpg(proc.pid, signal.SIGKILL)
            killed = True
            break
        time.sleep(0.02)
    proc.communicate(timeout=60)
    assert killed, "simulate finished before it could be interrupted"
    assert not (tmp_path / "smoke" / "responses.parquet").exists()
    n_done = len(list(batch_root.glob("*/resp_*.parquet")))
    assert 2 <= n_done < 8
    p = _isu("simulate", "--config", SMOKE, *sets)
    out, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    _, ref = reference_run
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "smoke" / "responses.parquet"),
                                  pd.read_parquet(ref / "responses.parquet"))
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "smoke" / "simulations.parquet"),
                                  pd.read_parquet(ref / "simulations.parquet"))


@pytest.mark.parametrize("yaml_text, words", [
    ("sample:\n  n_samples: 0\n", ["sample.n_samples=0"]),
    ("sample:\n  bogus: 1\n", ["unknown key 'sample.bogus'"]),
    ("design_space:\n  Dz: [0.006, 0.002]\n", ["Dz", "below"]),
    ("sample:\n  n_samples: ten\n", ["sample.n_samples='ten'"]),
    ("fit:\n  candidates: [gaussian]\n", ["fit.candidates.0='gaussian'", "kriging"]),
])
def test_bad_config_exits_2_with_one_line(tmp_path, yaml_text, words):
    f = tmp_path / "bad.yaml"
    f.write_text(yaml_text)
    p = _isu("sample", "--config", str(f))
    out, err = p.communicate(timeout=60)
    assert p.returncode == 2 and "Traceback" not in err
    line = err.strip().splitlines()
    assert len(line) == 1
    for w in words:
        assert w in line[0]


def test_damaged_or_stale_artifact_names_the_stage_to_rerun(reference_run, tmp_path):
    import shutil

    cfg0, ref = reference_run
    shutil.copytree(ref, tmp_path / "smoke")
    cfg = _cfg(tmp_path)
    # stale: the sample seed changed since the samples were drawn
    p = _isu("simulate", "--config", SMOKE, "--set", f"run.data_dir={tmp_path}", "--set", "sample.seed=99")
    out, err = p.communicate(timeout=60)
    assert p.returncode == 1 and "different config" in err and "make sample" in err
    # truncated responses.parquet
    path = tmp_path / "smoke" / "responses.parquet"
    path.write_bytes(path.read_bytes()[:200])
    p = _isu("fit", "--config", SMOKE, "--set", f"run.data_dir={tmp_path}")
    out, err = p.communicate(timeout=60)
    assert p.returncode == 1 and "Traceback" not in err
    assert "corrupted or truncated" in err and "make simulate" in err
    # missing input
    (tmp_path / "smoke" / "samples.parquet").unlink()
    p = _isu("simulate", "--config", SMOKE, "--set", f"run.data_dir={tmp_path}")
    _, err = p.communicate(timeout=60)
    assert p.returncode == 1 and "missing" in err and "sample" in err


def test_dask_backend_gives_the_local_result(reference_run, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    try:
        cfg = _cfg(tmp_path, "simulate.backend=dask", f"simulate.scheduler_address={cluster.scheduler_address}")
        run_stage("sample", cfg, log=lambda s: None)
        run_stage("simulate", cfg, log=lambda s: None)
    finally:
        cluster.close()
    _, ref = reference_run
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "smoke" / "responses.parquet"),
                                  pd.read_parquet(ref / "responses.parquet"))
