"""Refine on a synthetic problem whose metamodels are wrong in a region: a hidden jump the sample never saw.

Two quadratic bowls in the design space scaled to the unit cube, f1 = 1 + 4 |u - a|^2 and
f2 = 2000 (1 + 4 |u - b|^2): their Pareto set is the segment from a to b (n fixed at 3) and the knee of
the normalised front is its midpoint m. f1 jumps by 2 in a "stop regime": a known one the sample sees
(small Dz, away from the front, so the regime classifier exists) and a ball of radius R around m that no
sampled design lies in, so the metamodels fitted on the sample predict the smooth bowl there and
propose m (the ISU study's hidden stop orbit of issue 14, seed 1). Refine must find the jump within its budget (a refuted proposal, designs inside the ball),
keep the optimizer out of the refuted zone, converge, and recommend a design verified on the full model
that is on the verified front and outside the jump. The synthetic full model is the problem here, not a
stand-in for the ISU model: every value refine reads is computed from these closed forms.
"""
import numpy as np
import pandas as pd
import pytest
from scipy.stats import qmc

from pipeline.problems import problem_of
from pipeline.config import parse_config
from pipeline.model.parameters import DESIGN_VARIABLES
from pipeline.model.study import crank_length_of
from pipeline.surrogates.fitting import Metamodels, fit_metamodels
from pipeline.stages.optimize import optimize
from pipeline.stages.refine import refine

A = np.array([0.5, 0.2, 0.2, 0.3, 1.0 / 3.0])
B = np.array([0.5, 0.8, 0.8, 0.7, 1.0 / 3.0])
M = 0.5 * (A + B)
R = 0.12  # radius of the hidden jump around the knee [unit cube]
KNOWN = 0.15  # the known stop regime: u_Dz below this
JUMP = 2.0

CONFIG = {
    # the bowls are functions of the five variables, not of the ISU's features (n Dz^2): fit on the design
    "fit": {"candidates": ["gp_regimes"], "responses": ["f1", "f2"], "cv_folds": 3, "n_jobs": 1, "inputs": "design"},
    "optimize": {"pop_size": 40, "n_gen": 60},
    "refine": {"max_rounds": 8, "batch_size": 6, "boundary_designs": 0, "max_designs": 48, "n_gen": 30,
               "n_jobs": 1},
    "verify": {"front_points": 6},
    "audit": {"reference_point": [6.0, 12000.0]},
}


def _objectives(U):
    f1 = 1.0 + 4.0 * ((U - A) ** 2).sum(axis=1)
    hidden = np.sqrt(((U - M) ** 2).sum(axis=1)) < R
    stop = hidden | (U[:, 2] < KNOWN)
    return f1 + JUMP * stop, 2000.0 * (1.0 + 4.0 * ((U - B) ** 2).sum(axis=1)), hidden, stop


def _responses(X, ids, ctx):
    U = (X - ctx.lower) / (ctx.upper - ctx.lower)
    f1, f2, _, stop = _objectives(U)
    L2 = crank_length_of(X, ctx.params)
    df = pd.DataFrame(X, columns=list(DESIGN_VARIABLES))
    df["n"] = df["n"].round().astype(np.int64)
    df.insert(0, "sample_id", np.asarray(ids, dtype=np.int64))
    df["L2"], df["f1"], df["f2"], df["max_rms"], df["stop_contact"] = L2, f1, f2, 5.0, stop
    df["feasible"] = (L2 >= ctx.study.L2_min) & (L2 <= ctx.study.L2_max)
    df["status"], df["message"] = "ok", ""
    return df


@pytest.fixture(scope="module")
def refined():
    cfg = parse_config(CONFIG)
    ctx = problem_of(cfg)
    U = qmc.LatinHypercube(d=5, rng=7).random(120)
    U[:, 4] = (np.clip(np.floor(U[:, 4] * 4), 0, 3)) / 3.0  # n on its four levels
    U = U[np.sqrt(((U - M) ** 2).sum(axis=1)) > R + 0.05]  # the sample never sees the jump
    X = ctx.lower + U * (ctx.upper - ctx.lower)
    samples = _responses(X, np.arange(len(X)), ctx)
    fit = fit_metamodels(samples, cfg.fit, ctx)
    models = Metamodels(fit.models, fit.selection)
    pareto, proposal = optimize(models, cfg.optimize, ctx)

    def full_model(X, reasons, first_id, round_no):
        out = _responses(np.asarray(X, float), first_id + np.arange(len(X)), ctx)
        return out.assign(round=np.int64(round_no), reason=list(reasons))

    infill, history, _, _, record = refine(samples, models, pareto, proposal, cfg.refine, ctx, full_model)
    return cfg, ctx, samples, proposal, infill, history, record


def _unit(rows, ctx):
    return (rows[list(DESIGN_VARIABLES)].to_numpy(float) - ctx.lower) / (ctx.upper - ctx.lower)


def test_the_initial_proposal_lies_in_the_hidden_jump(refined):
    cfg, ctx, _, proposal, *_ = refined
    u = (np.array([proposal["design"][v] for v in DESIGN_VARIABLES], float) - ctx.lower) / (ctx.upper - ctx.lower)
    assert np.linalg.norm(u - M) < R  # the premise: the metamodels are wrong where they propose


def test_refine_finds_the_jump_and_converges_within_its_budget(refined):
    cfg, ctx, _, _, infill, history, record = refined
    assert history["refuted"].iloc[0]  # round 1's proposal verifies in the other regime
    U = _unit(infill, ctx)
    inside = infill[np.sqrt(((U - M) ** 2).sum(axis=1)) < R]
    assert len(inside) >= 2  # the jump is found: designs inside the ball, verified there
    assert record["refine"]["status"] == "converged"
    assert len(infill[infill["reason"] != "front_check"]) <= cfg.refine.max_designs
    # no later proposal inside a refuted zone
    refuted = infill[infill["sample_id"].isin([r["sample_id"] for r in record["refine"]["refuted"]])]
    props = infill[infill["reason"] == "proposal"]
    for _, r in refuted.iterrows():
        later = props[props["round"] > r["round"]]
        d = np.linalg.norm(_unit(later, ctx) - _unit(r.to_frame().T, ctx), axis=1)
        assert np.all(d >= cfg.refine.refuted_radius * (1 - 1e-9))
    assert not history["refuted"].iloc[-1]


def test_the_recommendation_is_verified_and_on_the_verified_front(refined):
    cfg, ctx, samples, _, infill, _, record = refined
    x = np.array([[record["design"][v] for v in DESIGN_VARIABLES]], float)
    f1, f2, _, stop = _objectives((x - ctx.lower) / (ctx.upper - ctx.lower))
    assert not stop[0]
    assert (record["f1"], record["f2"]) == pytest.approx((f1[0], f2[0]), rel=1e-12)  # the closed form's values
    every = pd.concat([samples, infill], ignore_index=True)
    every = every[every["feasible"]]
    F = every[["f1", "f2"]].to_numpy(float)
    assert not np.any(np.all(F <= [f1[0], f2[0]], axis=1) & np.any(F < [f1[0], f2[0]], axis=1))
    # close to the true front, found by brute force: no design dominates it by 3 % in both objectives
    rng = np.random.default_rng(0)
    t = rng.random((200_000, 1))
    U = A + t * (B - A) + rng.normal(0.0, 0.1, (200_000, 5)) * [0, 1, 1, 1, 0]
    g1, g2, _, _ = _objectives(U)
    assert not np.any((g1 < 0.97 * f1[0]) & (g2 < 0.97 * f2[0]))
    assert record["design"]["n"] == 3
    assert record["recommendation"]["decision_set"][0]["design"] is not None
