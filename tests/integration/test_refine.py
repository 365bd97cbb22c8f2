"""The refine stage on the smoke config with the real model: it says how it stopped, its history
agrees with its infill designs (errors checked by hand from infill.parquet), the recommendation is the
knee of the verified front (found by hand), a resume after kill -9 gives the uninterrupted result, and
max_rounds 0 leaves the initial front and proposal."""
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

from pipeline.problems import problem_of
from pipeline.artifacts import RunFolder
from pipeline.config import load_config, parse_config
from pipeline.model.parameters import DESIGN_VARIABLES
from pipeline.runner import run_stage
from pipeline.stages.refine_plan import boundary_candidates

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SMOKE = os.path.join(ROOT, "configs", "smoke.yaml")
REFINE_OUTPUTS = ("infill.parquet", "refine_history.csv", "metamodels", "pareto.csv", "optimum.json")
TIME_COLUMNS = ["simulate_time_s", "refit_time_s", "optimize_time_s", "time_s"]


def _read(path):
    hist = pd.read_csv(path / "refine_history.csv")
    opt = json.loads((path / "optimum.json").read_text())
    return pd.read_parquet(path / "infill.parquet"), hist, pd.read_csv(path / "pareto.csv"), opt


def _without_times(opt):
    opt = json.loads(json.dumps(opt))
    opt["proposal"]["nsga2"].pop("time_s", None)
    return opt


def _rounds(infill):
    """The infill of the rounds (without the front check, the final designs and the walk's)."""
    return infill[~infill["reason"].str.split(":").str[0].isin(["front_check", "final", "anchor"])]


def test_refine_stops_and_says_why(smoke_run):
    cfg, folder = smoke_run
    sec = cfg.refine
    infill, hist, _, opt = _read(folder.path)
    infill = _rounds(infill)
    r = opt["refine"]
    assert r["status"] in ("converged", "budget") and r["reason"].startswith(f"round {len(hist)}:")
    met = (hist["within_tolerance"] & (hist["hv_rel_change"] < sec.hv_share)).to_numpy()
    assert list(hist["status"]) == ["continue"] * (len(hist) - 1) + [r["status"]]
    assert not met[:-1].any()  # it did not run past a round that met both criteria
    if r["status"] == "converged":
        assert met[-1] and abs(hist["rel_error_f1"].iloc[-1]) <= sec.tol_f1
    else:
        assert not met[-1] and (len(hist) == sec.max_rounds or len(infill) >= sec.max_designs)
        assert len(infill) <= sec.max_designs


def test_history_agrees_with_the_infill_and_its_errors_are_pre_simulation(smoke_run, hand_hypervolume):
    cfg, folder = smoke_run
    infill_all, hist, pareto, opt = _read(folder.path)
    infill = _rounds(infill_all)
    samples = pd.read_parquet(folder.path / "responses.parquet")
    assert hist["designs_added"].sum() == len(infill)
    assert list(infill.groupby("round").size()) == list(hist.loc[hist["designs_added"] > 0, "designs_added"])
    assert list(hist["designs_simulated"]) == list(len(samples) + hist["designs_added"].cumsum())
    assert set(samples.columns) | {"round", "reason"} == set(infill.columns)
    # every design says why it was added, and the history counts them by reason
    reasons = infill["reason"].str.split(":").str[0]
    assert set(reasons) <= {"proposal", "miss", "boundary", "front"}
    for r in ("proposal", "miss", "boundary", "front"):
        assert list(hist[f"added_{r}"]) == [int((reasons[infill["round"] == k] == r).sum()) for k in hist["round"]]
    X_all = pd.concat([samples, infill_all])[list(DESIGN_VARIABLES)].to_numpy(float)
    assert len(np.unique(X_all, axis=0)) == len(X_all)  # no design simulated twice
    # round 1 judges the optimize stage's optimum, predicted by the fit stage's metamodels
    first = infill.sort_values("sample_id").iloc[0]
    init = json.loads((folder.path / "optimum_initial.json").read_text())
    assert [first[v] for v in DESIGN_VARIABLES] == pytest.approx([init["design"][v] for v in DESIGN_VARIABLES])
    assert hist["rel_error_f1"].iloc[0] == pytest.approx((init["f1_pred"] - first["f1"]) / first["f1"], rel=1e-12)
    assert hist["rel_error_f2"].iloc[0] == pytest.approx((init["f2_pred"] - first["f2"]) / first["f2"], rel=1e-12)
    # the last round: the metamodels' last proposal, predicted by the final metamodels, which never saw it
    k = int(hist["round"].iloc[-1])
    last = infill[infill["round"] == k].sort_values("sample_id").iloc[0]
    prop = opt["proposal"]
    x = np.array([[prop["design"][v] for v in DESIGN_VARIABLES]])
    if last["reason"] == "proposal":
        assert x[0] == pytest.approx(last[list(DESIGN_VARIABLES)].to_numpy(float))
        models = RunFolder(cfg).read("metamodels")
        for o in ("f1", "f2"):
            pred = float(models[o].predict(x)[0])
            assert prop[f"{o}_pred"] == pytest.approx(pred, rel=1e-9)
            assert prop["verified"][o] == last[o]
            assert hist[f"rel_error_{o}"].iloc[-1] == pytest.approx((pred - last[o]) / last[o], rel=1e-9)
    ver = pd.read_csv(folder.path / "verification.csv")
    row = ver[ver["role"] == "proposal"].iloc[0]
    assert row["f1"] == pytest.approx(prop["verified"]["f1"], rel=1e-12)
    # the hypervolume of the verified front, by hand: rectangles under the feasible staircase
    ref = np.array([opt["refine"]["reference_point"][o] for o in ("f1", "f2")])
    both = pd.concat([samples, infill])
    ok = both[(both["status"] == "ok") & both["feasible"].astype(bool)]
    hv = hand_hypervolume(ok[["f1", "f2"]].to_numpy(float), ref)
    assert hist["hypervolume"].iloc[-1] == pytest.approx(hv, rel=1e-9)
    base = ver[ver["role"] == "baseline"].iloc[0]
    assert ref == pytest.approx(cfg.audit.reference_factor * np.array([base["f1"], base["f2"]]), rel=1e-12)
    d = opt["refine"]["designs"]
    distinct = np.unique(np.vstack([X_all, ver[list(DESIGN_VARIABLES)].to_numpy(float)]), axis=0)
    assert d["total_distinct"] == len(distinct) and d["infill"] == len(infill_all)


def test_the_recommendation_is_the_knee_of_the_verified_front(smoke_run):
    """The verified front and its knee by hand: brute-force non-domination over every design simulated."""
    cfg, folder = smoke_run
    infill, _, _, opt = _read(folder.path)
    samples = pd.read_parquet(folder.path / "responses.parquet")
    both = pd.concat([samples, infill], ignore_index=True)
    ok = both[(both["status"] == "ok") & both["feasible"].astype(bool)]
    F = ok[["f1", "f2"]].to_numpy(float)
    dominated = [bool(np.any(np.all(F <= f, axis=1) & np.any(F < f, axis=1))) for f in F]
    front = ok[~np.array(dominated)]
    Ff = front[["f1", "f2"]].to_numpy(float)
    Fn = (Ff - Ff.min(axis=0)) / (Ff.max(axis=0) - Ff.min(axis=0))
    knee = front.iloc[int(np.argmin(Fn.sum(axis=1)))]
    assert [opt["design"][v] for v in DESIGN_VARIABLES] == pytest.approx(list(knee[list(DESIGN_VARIABLES)]))
    assert (opt["f1"], opt["f2"]) == (knee["f1"], knee["f2"])  # full-model values, not predictions
    rec = opt["recommendation"]
    assert rec["sample_id"] == knee["sample_id"] and rec["n_front"] == len(front)
    share = cfg.optimize.decision_share
    close = front[np.all(np.abs(Ff - Ff[int(np.argmin(Fn.sum(axis=1)))]) <= share * np.ptp(Ff, axis=0), axis=1)]
    assert sorted(d["sample_id"] for d in rec["decision_set"]) == sorted(close["sample_id"])
    ver = pd.read_csv(folder.path / "verification.csv")
    row = ver[ver["role"] == "optimum"].iloc[0]  # verify reruns the recommendation: the same numbers
    assert (row["f1"], row["f2"]) == pytest.approx((opt["f1"], opt["f2"]), rel=1e-12)


def _isu(*args, **kw):
    return subprocess.Popen([sys.executable, "-m", "pipeline.cli", *args], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


def test_resume_after_kill_gives_the_uninterrupted_result(smoke_run, tmp_path):
    cfg, folder = smoke_run
    shutil.copytree(folder.path, tmp_path / "smoke", ignore=shutil.ignore_patterns("refine_batches", *REFINE_OUTPUTS))
    sets = ["--set", f"run.data_dir={tmp_path}"]
    proc = _isu("refine", "--config", SMOKE, *sets, start_new_session=True)
    batches = tmp_path / "smoke" / "refine_batches"
    deadline, killed = time.time() + 180, False
    while time.time() < deadline and proc.poll() is None:
        if list(batches.glob("*/round_001/*/resp_*.parquet")):
            os.killpg(proc.pid, signal.SIGKILL)
            killed = True
            break
        time.sleep(0.02)
    proc.communicate(timeout=60)
    assert killed, "refine finished before it could be interrupted"
    assert not (tmp_path / "smoke" / "infill.parquet").exists()
    kept = {p: p.stat().st_mtime_ns for p in batches.glob("*/round_001/*/resp_*.parquet")}
    p = _isu("refine", "--config", SMOKE, *sets)
    _, err = p.communicate(timeout=600)
    assert p.returncode == 0, err
    assert all(p.stat().st_mtime_ns == t for p, t in kept.items())  # finished batches were not recomputed
    infill, hist, pareto, opt = _read(tmp_path / "smoke")
    infill0, hist0, pareto0, opt0 = _read(folder.path)
    pd.testing.assert_frame_equal(infill, infill0)
    pd.testing.assert_frame_equal(hist.drop(columns=TIME_COLUMNS), hist0.drop(columns=TIME_COLUMNS))
    pd.testing.assert_frame_equal(pareto, pareto0)
    assert _without_times(opt) == _without_times(opt0)


def test_max_rounds_0_keeps_the_initial_front_and_optimum(smoke_run, tmp_path):
    cfg, folder = smoke_run
    shutil.copytree(folder.path, tmp_path / "smoke", ignore=shutil.ignore_patterns("refine_batches", *REFINE_OUTPUTS))
    off = load_config(SMOKE, overrides=[f"run.data_dir={tmp_path}", "refine.max_rounds=0"])
    run_stage("refine", off, log=lambda s: None)
    infill, hist, pareto, opt = _read(tmp_path / "smoke")
    assert len(_rounds(infill)) == 0 and len(hist) == 0 and opt["refine"]["status"] == "off"
    pd.testing.assert_frame_equal(pareto, pd.read_csv(tmp_path / "smoke" / "pareto_initial.csv"))
    init = json.loads((tmp_path / "smoke" / "optimum_initial.json").read_text())
    assert opt["proposal"]["design"] == init["design"] and opt["proposal"]["f1_pred"] == init["f1_pred"]
    assert opt["refine"]["designs"]["infill"] == len(infill)  # the front check, the final and the walk's designs
    assert len(infill) <= cfg.verify.front_points + min(off.refine.final_designs + off.refine.anchor_designs,
                                                        off.refine.max_designs)


class _Stop:
    """A regime classifier with a known boundary: the stop regime for L1 above 0.5 m (logistic, 1 cm wide)."""

    def predict_proba_regime(self, X):
        return 1.0 / (1.0 + np.exp(-(np.asarray(X)[:, 0] - 0.5) / 0.01))


def test_boundary_designs_lie_in_the_uncertain_band_near_the_front():
    cfg = parse_config({})
    ctx = problem_of(cfg)
    front = np.array([[0.49, 0.30, 0.004, 0.008, 3], [0.52, 0.30, 0.004, 0.008, 3], [0.40, 0.30, 0.004, 0.008, 2]])
    B = boundary_candidates(_Stop(), front, 3, np.empty((0, 5)), cfg.refine, ctx, round_no=1)
    assert len(B) == 3
    p = _Stop().predict_proba_regime(B)
    assert np.all((p >= 0.2) & (p <= 0.8))  # |L1 - 0.5| <= 1.4 cm
    span = ctx.upper - ctx.lower
    near = np.abs((B[:, None, :] - front[None, :2, :]) / span).max(axis=2).min(axis=1)
    assert np.all(near < 6 * 0.05)  # within a few perturbation steps of a front design next to the boundary
    assert set(B[:, 4]) <= {3.0}  # n of the front designs there, kept
    assert len(np.unique(B, axis=0)) == 3


@pytest.mark.parametrize("raw, words", [
    ({"refine": {"boundary_designs": 4, "batch_size": 4}}, ["boundary_designs=4", "batch_size=4"]),
    ({"refine": {"uncertain_band": [0.9, 0.1]}}, ["refine.uncertain_band=[0.9, 0.1]", "low < high"]),
    ({"refine": {"max_rounds": -1}}, ["refine.max_rounds=-1"]),
    ({"verify": {"front_points": "some"}}, ["verify.front_points='some'", "'all'"]),
])
def test_bad_refine_settings_give_one_line(raw, words):
    from pipeline.config import ConfigError

    with pytest.raises(ConfigError) as e:
        parse_config(raw)
    assert "\n" not in str(e.value) and all(w in str(e.value) for w in words)
