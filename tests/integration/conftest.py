"""Shared fixtures of the integration tests: the smoke study, run once per session."""
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SMOKE_CONFIG = ROOT / "configs" / "smoke.yaml"


@pytest.fixture(scope="session")
def smoke_run(tmp_path_factory):
    """The whole pipeline (real model, every stage) on ``configs/smoke.yaml`` in a temporary data dir.

    Returns
    -------
    (Config, RunFolder)
    """
    from pipeline.config import load_config
    from pipeline.runner import run_all

    data_dir = tmp_path_factory.mktemp("smoke_data")
    cfg = load_config(SMOKE_CONFIG, overrides=[f"run.data_dir={data_dir}"])
    folder = run_all(cfg, log=lambda msg: None)
    return cfg, folder
