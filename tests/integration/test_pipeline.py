"""The whole pipeline end to end on configs/smoke.yaml with the real model (no mocks)."""
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.problems import problem_of
from pipeline.config import STAGES, load_config
from pipeline.graph import GRAPH
from pipeline.model.parameters import DESIGN_VARIABLES
from pipeline.model.study import evaluate_designs
from pipeline.runner import run_all

SMOKE_CONFIG = Path(__file__).resolve().parents[2] / "configs" / "smoke.yaml"

ARTIFACTS = {
    "samples.parquet": ["sample_id", *DESIGN_VARIABLES, "L2"],
    "simulations.parquet": ["sample_id", "condition_id", "orbit_id", "status", "message", "rms_acceleration",
                            "max_side_force", "basin_share", "from_rest"],
    "responses.parquet": ["sample_id", *DESIGN_VARIABLES, "L2", "status", "f1", "f2", "max_rms", "feasible",
                          "stop_contact", "n_orbits_T20_f2", "side_T20_f2", "stop_T20_f2", "worst_differs",
                          "n_failed_starts"],
    "validation.csv": ["response", "model", "split", "r2", "rmse", "fit_time_s", "selected"],
    "predictions.csv": ["response", "model", "sample_id", "split", "actual", "predicted"],
    "sobol.csv": ["response", "variable", "first_order", "total", "total_low", "total_high", "share_percent",
                  "distinguishable"],
    "pareto.csv": [*DESIGN_VARIABLES, "L2", "f1_pred", "f2_pred", "max_rms_pred", "feasible_pred"],
    "verification.csv": ["role", *DESIGN_VARIABLES, "f1_pred", "f1", "f2_pred", "f2", "rel_error_f1", "feasible",
                         "improvement_f1_percent", "improvement_f2_percent", "f1_from_rest", "f2_from_rest",
                         "f1_worst", "f2_worst", "worst_differs"],
    "verification_conditions.csv": ["design_id", "role", "condition_id", "orbit_id", "rms_acceleration",
                                    "basin_share", "from_rest"],
    "basins.parquet": ["w0", "v0", "orbit", "status_code", "reason", "rms_acceleration", "stop_penetration",
                       "basin_share", "from_rest"],
}


def test_every_artifact_exists_with_its_columns(smoke_run):
    cfg, folder = smoke_run
    for name, cols in ARTIFACTS.items():
        df = pd.read_parquet(folder.path / name) if name.endswith("parquet") else pd.read_csv(folder.path / name)
        assert len(df) > 0, name
        assert set(cols) <= set(df.columns), (name, set(cols) - set(df.columns))
    manifest = json.loads((folder.path / "manifest.json").read_text())
    assert set(ARTIFACTS) <= set(manifest["artifacts"])
    assert {out for node in GRAPH if not node.on_demand for out in node.outputs} <= set(manifest["artifacts"])  # every default stage's outputs
    assert set(STAGES) <= set(manifest["timings"])
    assert {"numpy", "scipy", "smt", "pymoo"} <= set(manifest["versions"])
    assert (folder.path / "metamodels" / "selection.json").exists()
    assert json.loads((folder.path / "optimum.json").read_text())["design"].keys() == set(DESIGN_VARIABLES)


def test_validation_is_on_designs_the_model_did_not_see(smoke_run):
    cfg, folder = smoke_run
    val = pd.read_csv(folder.path / "validation.csv")
    pred = pd.read_csv(folder.path / "predictions.csv")
    for (response, model), rows in val[val["split"] == "test"].groupby(["response", "model"]):
        p = pred[(pred["response"] == response) & (pred["model"] == model)]
        test_ids = set(p.loc[p["split"] == "test", "sample_id"])
        train_ids = set(pred.loc[(pred["response"] == response) & (pred["split"] == "train"), "sample_id"])
        assert test_ids and train_ids and not (test_ids & train_ids)
        t = p[p["split"] == "test"]
        ss_res = ((t["actual"] - t["predicted"]) ** 2).sum()
        ss_tot = ((t["actual"] - t["actual"].mean()) ** 2).sum()
        assert rows["r2"].iloc[0] == pytest.approx(1 - ss_res / ss_tot, rel=1e-9, abs=1e-12)
        assert rows["n_eval"].iloc[0] == len(t)


def test_the_optimum_satisfies_the_constraints_on_the_full_model(smoke_run):
    cfg, folder = smoke_run
    ctx = problem_of(cfg)
    opt = json.loads((folder.path / "optimum.json").read_text())
    assert opt["proposal"]["feasible_found"] is True and opt["feasible"] is True  # recommended: feasible, verified
    d = opt["design"]
    assert d["n"] == int(d["n"])
    res = evaluate_designs([d], ctx.study, ctx.params, eos=ctx.eos, ride_settings=ctx.ride)
    assert cfg.study.orbit == "worst" and res.orbit == "worst"  # the default: every steady state
    assert res.status[0] == "ok" and res.n_failed_starts.sum() == 0
    assert res.rms.max() <= cfg.study.rms_limit_m_s2
    assert cfg.study.L2_min_m - 1e-9 <= res.L2[0] <= cfg.study.L2_max_m + 1e-9
    ver = pd.read_csv(folder.path / "verification.csv")
    row = ver[ver["role"] == "optimum"].iloc[0]
    assert row["f1"] == pytest.approx(res.f1[0], rel=1e-9) and row["f2"] == pytest.approx(res.f2[0], rel=1e-9)
    assert bool(row["feasible"])
    lo, hi = ctx.lower, ctx.upper
    x = np.array([d[k] for k in DESIGN_VARIABLES])
    assert np.all(x >= lo - 1e-12) and np.all(x <= hi + 1e-12)


def test_rerun_skips_stages_that_are_up_to_date(smoke_run):
    cfg, folder = smoke_run
    lines = []
    run_all(cfg, log=lines.append)
    skipped = [l for l in lines if "up to date, skipped" in l]
    assert len(skipped) == len(STAGES)  # every stage, the report too: nothing changed


def test_a_study_with_no_feasible_design_finishes_and_says_so(tmp_path):
    """At 0.2 m and 3 Hz no design meets RMS <= 25 (MODEL.md section 7): the pipeline still ends,
    and the full model says the chosen point is infeasible (whatever the metamodels predicted)."""
    cfg = load_config(SMOKE_CONFIG, overrides=[f"run.data_dir={tmp_path}", "run.name=a020", "study.amplitude_m=0.2",
                                               "study.frequencies_Hz=[3]", "study.temperatures_C=[20]",
                                               "sample.n_samples=30", "simulate.max_failed_share=0.9",
                                               "fit.candidates=[kriging,quadratic]"])
    folder = run_all(cfg, log=lambda s: None)
    resp = pd.read_parquet(folder.path / "responses.parquet")
    assert not resp["feasible"].any()
    ver = pd.read_csv(folder.path / "verification.csv")
    assert not ver["feasible"].any()
    assert ver.loc[ver["role"] == "optimum", "max_rms"].iloc[0] > cfg.study.rms_limit_m_s2
    assert (folder.path / "report" / "report.html").exists()
