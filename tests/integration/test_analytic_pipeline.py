"""Every stage on the second problem (configs/constr-mi.yaml, mixed-integer CONSTR with a closed-form front):
the verified front recovers the known front, and the report renders."""
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.config import STAGES, load_config
from pipeline.moo import verified_front
from pipeline.moo.designs import design_columns, pipeline_designs
from pipeline.moo.hypervolume import hypervolume
from pipeline.problem import objective_names
from pipeline.problems import problem_of
from pipeline.problems.analytic import known_hypervolume
from pipeline.runner import run_all

CONFIG = Path(__file__).resolve().parents[2] / "configs" / "constr-mi.yaml"


@pytest.fixture(scope="module")
def analytic_run(tmp_path_factory):
    cfg = load_config(CONFIG, overrides=[f"run.data_dir={tmp_path_factory.mktemp('analytic_data')}"])
    start = time.perf_counter()
    folder = run_all(cfg, log=lambda msg: None)
    return cfg, folder, time.perf_counter() - start


def test_every_stage_runs_in_under_a_minute(analytic_run):
    cfg, folder, wall = analytic_run
    assert wall < 60.0, f"the run took {wall:.1f} s"
    import json
    assert set(STAGES) <= set(json.loads((folder.path / "manifest.json").read_text())["timings"])


def test_the_verified_front_recovers_the_known_front(analytic_run):
    cfg, folder, _ = analytic_run
    problem = problem_of(cfg)
    path = folder.path
    infill = pd.read_parquet(path / "infill.parquet") if (path / "infill.parquet").exists() else None
    designs = pipeline_designs(pd.read_parquet(path / "responses.parquet"), pd.read_csv(path / "verification.csv"),
                               design_columns(problem), infill)
    front = designs.iloc[verified_front(designs, objective_names(problem), problem.space.names)]
    base = problem.evaluate(problem.space.array(problem.references["baseline"]), [0]).responses
    ref = cfg.audit.reference_factor * base[["f1", "f2"]].to_numpy(float)[0]  # the pipeline's rule
    ratio = hypervolume(front[["f1", "f2"]].to_numpy(float), ref) / known_hypervolume(ref)
    assert 0.99 <= ratio <= 1.0 + 1e-9, ratio
    assert set(front["x2"]) == {0, 1, 2}  # a design on each of the three pieces


def test_the_report_renders(analytic_run):
    cfg, folder, _ = analytic_run
    html = (folder.path / "report" / "report.html").read_text()
    assert len(html) > 1000 and "constr-mi" in html and "ratio verified / known" in html
    assert (folder.path / "report" / "pareto_front.png").stat().st_size > 0
