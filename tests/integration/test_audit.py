"""The audit stage (NSGA-II on the full model) on the smoke config with a tiny budget, the real model:
its artifacts, the report's comparison, resume after kill -9, and the hypervolume against a hand value."""
import json
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

from pipeline.config import load_config
from pipeline.runner import run_stage
from pipeline.moo import hypervolume
from pipeline.moo import compare_fronts
from pipeline.problems import problem_of
from pipeline.stages.audit import front_columns

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SMOKE = os.path.join(ROOT, "configs", "smoke.yaml")
#: 8 x 3 = 24 designs in 12 checkpoint batches of 2, one worker: small, and slow enough to interrupt.
TINY = ["audit.pop_size=8", "audit.n_gen=3", "audit.batch_size=2", "audit.n_jobs=1"]
QUIET = dict(log=lambda s: None)


def _cfg(data_dir):
    return load_config(SMOKE, overrides=[f"run.data_dir={data_dir}", *TINY])


def _isu(*args, **kw):
    return subprocess.Popen([sys.executable, "-m", "pipeline.cli", *args], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


def test_hypervolume_of_a_hand_computed_2d_front():
    # Staircase of (1, 3), (2, 2), (3, 1) up to (4, 4): 3 x 1 + 2 x 1 + 1 x 1 = 6.
    front = np.array([[1.0, 3.0], [2.0, 2.0], [3.0, 1.0]])
    assert hypervolume(front, [4.0, 4.0]) == pytest.approx(6.0, rel=1e-12)
    # A dominated point, one beyond the reference point and one on its edge add nothing.
    extra = np.vstack([front, [[3.0, 3.0], [5.0, 0.5], [4.0, 0.5], [np.nan, 0.1]]])
    assert hypervolume(extra, [4.0, 4.0]) == pytest.approx(6.0, rel=1e-12)
    assert hypervolume(np.empty((0, 2)), [4.0, 4.0]) == 0.0
    # (2, 2) alone: 2 x 2 = 4, so the ratio of the staircase to it is 6 / 4.
    cmp = compare_fronts(front, [[2.0, 2.0]], [4.0, 4.0])
    assert cmp["ratio"] == pytest.approx(1.5, rel=1e-12)
    assert np.isnan(compare_fronts(front, [[5.0, 5.0]], [4.0, 4.0])["ratio"])


@pytest.fixture(scope="module")
def audited(smoke_run, tmp_path_factory):
    """A copy of the smoke run with an uninterrupted tiny audit in it (the session's run stays as it was)."""
    _, folder = smoke_run
    data = tmp_path_factory.mktemp("audited")
    shutil.copytree(folder.path, data / "smoke", ignore=shutil.ignore_patterns(".locks"))
    cfg = _cfg(data)
    run_stage("audit", cfg, **QUIET)
    return cfg, data / "smoke"


def test_run_all_leaves_the_audit_out(smoke_run):
    _, folder = smoke_run
    manifest = folder.manifest()
    assert "audit" not in manifest["timings"] and "audit.json" not in manifest["artifacts"]
    assert "## Audit" not in (folder.path / "report" / "report.md").read_text()


def test_audit_writes_its_front_and_record(audited, smoke_run):
    cfg, path = audited
    front = pd.read_csv(path / "audit_front.csv")
    rec = json.loads((path / "audit.json").read_text())
    assert list(front.columns) == front_columns(problem_of(cfg)) and len(front) == rec["n_front"] >= 1
    assert front["feasible"].all() and (front["max_rms"] <= cfg.study.rms_limit_m_s2).all()
    assert front["L2"].between(cfg.study.L2_min_m, cfg.study.L2_max_m).all()
    F = front[["f1", "f2"]].to_numpy()
    dominated = [(np.all(F <= f, axis=1) & np.any(F < f, axis=1)).any() for f in F]
    assert not any(dominated)
    assert rec["evaluations"] == 24 and rec["budget"] == {"pop_size": 8, "n_gen": 3, "seed": 2025,
                                                          "planned_designs": 24}
    assert rec["designs"] <= 24 and rec["simulations"] == 24 * len(cfg.study.temperatures_C)
    assert rec["batches"] == {"total": 12, "loaded": 0, "computed": 12, "replaced": 0}
    # The reference point: 1.1 x the baseline that the verify stage simulated on its own.
    ver = pd.read_csv(smoke_run[1].path / "verification.csv")
    base = ver[ver["role"] == "baseline"].iloc[0]
    assert [rec["reference_point"]["f1"], rec["reference_point"]["f2"]] == pytest.approx(
        [1.1 * base["f1"], 1.1 * base["f2"]], rel=1e-12)
    assert 0 < rec["hypervolume"] < (rec["reference_point"]["f1"] - F[:, 0].min()) * (
        rec["reference_point"]["f2"] - F[:, 1].min())
    assert rec["best_f1"]["f1"] == F[:, 0].min() and rec["best_f2"]["f2"] == F[:, 1].min()
    assert rec["knee"]["eval_id"] in set(front["eval_id"])


def test_report_shows_the_hypervolume_ratio(audited):
    cfg, path = audited
    folder = run_stage("report", cfg, skip_current=True, **QUIET)  # not skipped: the audit is newer
    md = (path / "report" / "report.md").read_text()
    assert "## Audit: NSGA-II on the full model" in md and (path / "report" / "audit_fronts.png").stat().st_size
    table = pd.read_csv(path / "report" / "audit_comparison.csv")
    rec = json.loads((path / "audit.json").read_text())
    hv_s, hv_d = table["hypervolume"]
    assert hv_d == pytest.approx(rec["hypervolume"], rel=1e-12)  # the report's and the audit's computation
    assert hv_s > 0 and f"ratio surrogate / direct {hv_s / hv_d:.4f}" in md
    assert table["designs simulated"][1] == rec["designs"]
    # The surrogate pipeline's designs: at least its sample (and the audit's: what NSGA-II evaluated).
    assert table["designs simulated"][0] >= cfg.sample.n_samples
    logs = []
    run_stage("report", cfg, skip_current=True, log=logs.append)
    assert any("up to date, skipped" in line for line in logs)
    assert folder.is_current("audit.json")


def test_resumed_audit_after_kill_gives_the_uninterrupted_front(audited, tmp_path):
    _, ref = audited
    sets = [a for o in (f"run.data_dir={tmp_path}", *TINY) for a in ("--set", o)]
    proc = _isu("audit", "--config", SMOKE, *sets, start_new_session=True)
    batches = tmp_path / "smoke" / "audit_batches"
    deadline, killed = time.time() + 180, False
    while time.time() < deadline and proc.poll() is None:
        if batches.exists() and len(list(batches.glob("*/resp_*.parquet"))) >= 3:
            os.killpg(proc.pid, signal.SIGKILL)
            killed = True
            break
        time.sleep(0.02)
    proc.communicate(timeout=60)
    assert killed, "the audit finished before it could be interrupted"
    assert not (tmp_path / "smoke" / "audit_front.csv").exists()
    n_done = len(list(batches.glob("*/resp_*.parquet")))
    assert 3 <= n_done < 12
    p = _isu("audit", "--config", SMOKE, *sets)
    _, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    rec = json.loads((tmp_path / "smoke" / "audit.json").read_text())
    assert rec["batches"]["loaded"] == n_done and rec["batches"]["computed"] == 12 - rec["batches"]["loaded"]
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "smoke" / "audit_front.csv"),
                                  pd.read_csv(ref / "audit_front.csv"))
    ref_rec = json.loads((ref / "audit.json").read_text())
    for key in ("hypervolume", "reference_point", "knee", "best_f1", "best_f2", "designs", "evaluations"):
        assert rec[key] == ref_rec[key], key
