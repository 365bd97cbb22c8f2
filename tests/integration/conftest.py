"""Shared fixtures of the integration tests: the smoke study, run once per session."""
from pathlib import Path

import numpy as np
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


def staircase_hypervolume(F, ref):
    """The hypervolume of 2-D points up to ``ref`` by hand: rectangles under the non-dominated staircase."""
    F = np.asarray(F, float)
    F = F[np.all(F < ref, axis=1)]
    F = F[np.lexsort((F[:, 1], F[:, 0]))]
    hv, best = 0.0, ref[1]
    for f1, f2 in F:
        if f2 < best:
            hv += (ref[0] - f1) * (best - f2)
            best = f2
    return hv


@pytest.fixture(scope="session")
def hand_hypervolume():
    """:func:`staircase_hypervolume`, for the tests that check a hypervolume by hand."""
    return staircase_hypervolume
