"""The whole pipeline end to end on configs/terrain-smoke.yaml (the terrain problem, real model, no mocks)."""
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.config import STAGES, load_config
from pipeline.model.terrain import evaluate_terrain
from pipeline.problems import problem_of
from pipeline.runner import run_all

CONFIG = Path(__file__).resolve().parents[2] / "configs" / "terrain-smoke.yaml"


@pytest.fixture(scope="module")
def terrain_run(smoke_run):
    """The terrain smoke study beside the sinusoid smoke study, which it names as its companion run."""
    smoke_cfg, _ = smoke_run
    cfg = load_config(CONFIG, overrides=[f"run.data_dir={smoke_cfg.run.data_dir}", f"run.companion={smoke_cfg.run.name}"])
    return cfg, run_all(cfg, log=lambda msg: None)


def test_every_stage_ran_and_the_tables_are_the_terrain_problem_s(terrain_run):
    cfg, folder = terrain_run
    manifest = json.loads((folder.path / "manifest.json").read_text())
    assert set(STAGES) <= set(manifest["timings"])
    resp = pd.read_parquet(folder.path / "responses.parquet")
    assert len(resp) == cfg.sample.n_samples
    assert {"f1", "f2", "aw_T20_v10", "side_T120_v10", "stop_T20_v10", "stop_contact", "feasible"} <= set(resp.columns)
    sims = pd.read_parquet(folder.path / "simulations.parquet")
    assert len(sims) == cfg.sample.n_samples * 2 * 1  # designs x conditions x roads
    val = pd.read_csv(folder.path / "validation.csv")
    assert set(val["response"]) == {"f1", "f2"}


def test_the_recommendation_is_verified_on_the_full_model(terrain_run):
    cfg, folder = terrain_run
    optimum = json.loads((folder.path / "optimum.json").read_text())
    ver = pd.read_csv(folder.path / "verification.csv")
    opt = ver[ver["role"] == "optimum"].iloc[0]
    assert set(ver["role"]) >= {"optimum", "baseline", "paper_optimum"}
    assert {"ride_limit_m_s", "ride_limit_note"} <= set(ver.columns)
    # verification.csv's full-model values of the recommendation are optimum.json's (chosen on verified designs)
    for o in ("f1", "f2"):
        assert opt[o] == pytest.approx(optimum[o], rel=0.01)
    # and the model's own entry point agrees with the table
    problem = problem_of(cfg)
    X = problem.space.array(optimum["design"])
    ref = evaluate_terrain(X, cfg.terrain.settings(), problem.params, terrain=cfg.terrain.numerics())
    assert ref.f1[0] == pytest.approx(opt["f1"], rel=1e-9) and ref.f2[0] == pytest.approx(opt["f2"], rel=1e-9)


def test_the_report_renders_with_the_terrain_section(terrain_run):
    _, folder = terrain_run
    report = folder.path / "report"
    for name in ("report.md", "report.html", "pareto_front.png", "terrain_road_psd.png", "terrain_wk.png",
                 "terrain_aw_speed.png"):
        assert (report / name).stat().st_size > 0, name
    md = (report / "report.md").read_text()
    assert "## Recommendation" in md and "terrain_aw_speed.png" in md and "ride_limit_m_s" in md
    sweeps = pd.read_parquet(folder.path / "trajectories.parquet")
    assert set(sweeps["role"]) == {"baseline", "paper_optimum", "optimum"} and np.isfinite(sweeps["aw"]).all()


def test_the_report_shows_both_recommendations_in_both_studies(terrain_run, smoke_run):
    cfg, folder = terrain_run
    _, smoke = smoke_run
    table = pd.read_csv(folder.path / "companion.csv")
    assert list(table["design"]) == ["baseline", "paper_optimum", "terrain_recommendation", "sinusoid_recommendation"]
    theirs = json.loads((smoke.path / "optimum.json").read_text())["design"]
    assert {k: table.iloc[3][k] for k in theirs} == pytest.approx(theirs)
    ver = pd.read_csv(folder.path / "verification.csv")
    mine = ver[ver["role"] == "optimum"].iloc[0]  # the terrain columns are this study's verified values
    assert table.iloc[2]["terrain_f1"] == pytest.approx(mine["f1"], rel=1e-9)
    assert table.iloc[2]["terrain_f2"] == pytest.approx(mine["f2"], rel=1e-9)
    theirs_ver = pd.read_csv(smoke.path / "verification.csv")
    rec = theirs_ver[theirs_ver["role"] == "optimum"].iloc[0]  # the same study section as the smoke study's
    assert table.iloc[3]["sinusoid_f1"] == pytest.approx(rec["f1"], rel=1e-9)
    assert table.iloc[3]["sinusoid_f2"] == pytest.approx(rec["f2"], rel=1e-9)
    md = (folder.path / "report" / "report.md").read_text()
    assert "## Both studies" in md and "the sinusoid study's recommendation" in md
