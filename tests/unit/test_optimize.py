"""The optimize stage on known test problems (not the ISU model).

The metamodels are replaced by analytic functions with a known answer, in
scaled coordinates u = (x - lower) / (upper - lower):

- f1 = |u - a|^2, f2 = |u - b|^2 (isotropic quadratics),
- max_rms = 20 + 10 u_Dz, so the RMS limit 25 m/s^2 means u_Dz <= 1/2,
- L2 = crank_length_of(L1) within [0.13, 0.19] m, an interval of u_L1.

The feasible set is then a box in u, and the constrained Pareto set is the
clipped segment {clip(a + t (b - a)) : 0 <= t <= 1}: a weighted sum of the two
quadratics is |u - m|^2 + const with m on the segment, and its minimiser over
a box is m clipped coordinate by coordinate. a and b share n = 3, so n = 3 is
optimal for both objectives.
"""
import json

import numpy as np
import pandas as pd
import pytest
from scipy.optimize import brentq

from pipeline.problems import problem_of
from pipeline.config import parse_config
from pipeline.model.parameters import DESIGN_VARIABLES, sun2025
from pipeline.model.study import crank_length_of
from pipeline.stages import StageError
from pipeline.moo import Scalarization
from pipeline.moo.nsga import extract_front, make_repair, pooled_nsga2, run_nsga2
from pipeline.moo.predicted import SurrogateStudy
from pipeline.moo.optimum import optimize

# n_jobs 1: the recording metamodels count the designs they are asked about in this process
CFG = parse_config({"optimize": {"pop_size": 60, "n_gen": 100, "seed": 11, "n_jobs": 1}})
CTX = problem_of(CFG)
LO, HI = CTX.lower, CTX.upper
P = sun2025()
N_COL = DESIGN_VARIABLES.index("n")
DZ_COL = DESIGN_VARIABLES.index("Dz")
U_N3 = (3 - LO[N_COL]) / (HI[N_COL] - LO[N_COL])
A = np.array([0.1, 0.2, 0.2, 0.3, U_N3])  # L1 below the L2 lower limit, Dz inside
B = np.array([1.0, 0.7, 0.8, 0.6, U_N3])  # L1 above the L2 upper limit, Dz beyond the RMS limit


def scaled(X):
    return (np.asarray(X, float) - LO) / (HI - LO)


def u_of_L1_at(L2_target):
    """u_L1 where crank_length_of(L1) = L2_target (L2 rises with L1)."""
    def g(L1):
        x = np.array([[L1, 0.3, 0.004, 0.008, 3.0]])
        return crank_length_of(x, P)[0] - L2_target
    return (brentq(g, LO[0], HI[0], xtol=1e-12) - LO[0]) / (HI[0] - LO[0])


U_L1_MIN, U_L1_MAX = u_of_L1_at(0.13), u_of_L1_at(0.19)


class Quadratic:
    """|u - c|^2; records every design it is asked about."""

    def __init__(self, centre):
        self.centre = np.asarray(centre, float)
        self.calls = []

    def predict(self, X):
        self.calls.append(np.array(X, copy=True))
        return ((scaled(X) - self.centre) ** 2).sum(axis=1)


class LinearRMS:
    def __init__(self, offset=20.0, slope=10.0):
        self.offset, self.slope = offset, slope

    def predict(self, X):
        return self.offset + self.slope * scaled(X)[:, DZ_COL]


def models(rms=True, rms_offset=20.0):
    m = {"f1": Quadratic(A), "f2": Quadratic(B)}
    if rms:
        m["max_rms"] = LinearRMS(offset=rms_offset)
    return m


def section(**kw):
    return CFG.optimize.model_copy(update=kw)


def true_pareto_set(rms=True, n_t=4001):
    t = np.linspace(0.0, 1.0, n_t)[:, None]
    S = A + t * (B - A)
    S[:, 0] = np.clip(S[:, 0], U_L1_MIN, U_L1_MAX)
    if rms:
        S[:, DZ_COL] = np.minimum(S[:, DZ_COL], 0.5)
    return S


def distance_to_set(U, S):
    return np.sqrt(((U[:, None, :] - S[None, :, :]) ** 2).sum(axis=2)).min(axis=1)


def assert_near_true_front(pareto, S):
    """Front points close to the known Pareto set, in objective space (GD) and in u (looser: NSGA-II
    converges in the objectives well before the design variables), and covering it (IGD)."""
    U = scaled(pareto[list(DESIGN_VARIABLES)].to_numpy(float))
    FS = np.column_stack([((S - A) ** 2).sum(axis=1), ((S - B) ** 2).sum(axis=1)])
    F = pareto[["f1_pred", "f2_pred"]].to_numpy()
    gd = distance_to_set(F, FS)  # the true front spans about 0..1.5 in each objective
    assert np.median(gd) < 0.01 and gd.max() < 0.05, (np.median(gd), gd.max())
    igd = distance_to_set(FS[::20], F)
    assert igd.max() < 0.08, igd.max()
    du = distance_to_set(U, S)  # a random design is about 0.5 away
    assert np.median(du) < 0.08 and du.max() < 0.2, (np.median(du), du.max())


def independent_constraints_hold(df_or_X, rms=True):
    X = df_or_X[list(DESIGN_VARIABLES)].to_numpy(float) if isinstance(df_or_X, pd.DataFrame) else df_or_X
    L2 = crank_length_of(X, P)
    ok = (L2 >= 0.13) & (L2 <= 0.19)
    if rms:
        ok &= LinearRMS().predict(X) <= 25.0
    return ok


@pytest.fixture(scope="module")
def default_run():
    m = models()
    pareto, optimum = optimize(m, section(), CTX)
    return m, pareto, optimum


def test_repair_rounds_only_n_and_keeps_it_in_bounds():
    rng = np.random.default_rng(0)
    X = LO + rng.random((200, 5)) * (HI - LO)
    X[:3, N_COL] = [1.2, 5.6, 3.5]  # outside the bounds and a tie
    Xr = make_repair(CTX.space)._do(None, X.copy())
    cont = [j for j in range(5) if j != N_COL]
    np.testing.assert_array_equal(Xr[:, cont], X[:, cont])
    assert np.all(Xr[:, N_COL] == np.round(Xr[:, N_COL]))
    assert set(np.unique(Xr[:, N_COL])) <= {2.0, 3.0, 4.0, 5.0}
    assert Xr[0, N_COL] == 2.0 and Xr[1, N_COL] == 5.0
    np.testing.assert_array_equal(Xr[3:, N_COL], np.round(X[3:, N_COL]))


def test_front_is_near_the_known_pareto_set_and_feasible(default_run):
    m, pareto, optimum = default_run
    assert optimum["feasible_found"] is True
    assert len(pareto) == optimum["n_front"] >= 20
    assert_near_true_front(pareto, true_pareto_set())
    U = scaled(pareto[list(DESIGN_VARIABLES)].to_numpy(float))
    # every front point satisfies the constraints, checked independently
    assert independent_constraints_hold(pareto).all()
    assert pareto["feasible_pred"].all()
    np.testing.assert_allclose(pareto["L2"], crank_length_of(pareto[list(DESIGN_VARIABLES)].to_numpy(float), P))
    # the L2 limits bind: the front reaches both ends of the L1 interval they allow
    u1 = U[:, 0]
    assert u1.min() < U_L1_MIN + 0.02 and u1.max() > U_L1_MAX - 0.02
    # and the RMS constraint binds on the branch towards b
    assert LinearRMS().predict(pareto[list(DESIGN_VARIABLES)].to_numpy(float)).max() > 24.5
    assert list(pareto["f1_pred"]) == sorted(pareto["f1_pred"])


def test_metamodels_are_only_ever_asked_about_integer_n(default_run):
    m, pareto, optimum = default_run
    asked = np.vstack(m["f1"].calls)
    assert len(asked) > 60 * 100
    assert np.all(asked[:, N_COL] == np.round(asked[:, N_COL]))
    assert pareto["n"].dtype == np.int64 and (pareto["n"] == 3).all()
    # the frame's predictions belong to the integer designs it reports
    np.testing.assert_allclose(pareto["f1_pred"], Quadratic(A).predict(pareto[list(DESIGN_VARIABLES)].to_numpy(float)))
    assert isinstance(optimum["design"]["n"], int)


def test_optimum_record_is_json_and_complete(default_run):
    _, pareto, optimum = default_run
    text = json.dumps(optimum, allow_nan=False)
    back = json.loads(text)
    for key in ("design", "L2", "f1_pred", "f2_pred", "max_rms_pred", "selection", "polish", "feasible_found",
                "n_front", "nsga2"):
        assert key in back
    assert set(back["design"]) == set(DESIGN_VARIABLES)
    assert set(back["polish"]) >= {"method", "improved", "message"}
    assert back["nsga2"]["n_evals"] >= CFG.optimize.pop_size * CFG.optimize.n_gen * 0.5
    assert back["selection"] == "knee"
    x = np.array([[back["design"][k] for k in DESIGN_VARIABLES]])
    assert independent_constraints_hold(x).all()
    assert back["f1_pred"] == pytest.approx(Quadratic(A).predict(x)[0])


def test_knee_weighted_and_bound_selection_on_a_hand_front():
    F = np.array([[0.0, 1.0], [0.2, 0.3], [0.5, 0.1], [1.0, 0.0]])
    # chord f1n + f2n = 1; distances (1 - sum)/sqrt2: 0, 0.354, 0.283, 0
    i, det = Scalarization("knee", F).choose(F)
    assert i == 1 and det["distance_to_chord"] == pytest.approx(0.5 / np.sqrt(2))
    assert Scalarization("weighted", F, weights=(0.9, 0.1)).choose(F)[0] == 0
    assert Scalarization("weighted", F, weights=(0.1, 0.9)).choose(F)[0] == 3
    i, det = Scalarization("f1_bound", F, bound=0.45).choose(F)
    assert i == 1 and det["bound_met"]
    i, det = Scalarization("f2_bound", F, bound=0.2).choose(F)
    assert i == 2 and det["bound_met"]
    i, det = Scalarization("f1_bound", F + 1.0, bound=0.5).choose(F + 1.0)
    assert i == 0 and not det["bound_met"]  # nothing meets it: the nearest point


def _front_scalarization(pareto, optimum, x, sel):
    """The selection's merit at design x, normalised over the reported front (recomputed here)."""
    F = pareto[["f1_pred", "f2_pred"]].to_numpy()
    ideal, span = F.min(axis=0), F.max(axis=0) - F.min(axis=0)
    f = np.array([Quadratic(A).predict(x)[0], Quadratic(B).predict(x)[0]])
    fn = (f - ideal) / span
    w = {"knee": (1, 1), "weighted": sel.weights, "f1_bound": (0, 1), "f2_bound": (1, 0)}[sel.selection]
    return float(np.dot(w, fn)), f


@pytest.mark.parametrize("method", ["slsqp", "nelder-mead"])
@pytest.mark.parametrize("selection", [dict(selection="knee"), dict(selection="weighted", weights=(0.8, 0.2)),
                                       dict(selection="f1_bound", bound=0.3)])
def test_polish_never_returns_a_worse_or_infeasible_point(method, selection):
    rough = dict(pop_size=20, n_gen=8, seed=3, **selection)  # a short run leaves room to polish
    p0, o0 = optimize(models(), section(polish="none", **rough), CTX)
    p1, o1 = optimize(models(), section(polish=method, **rough), CTX)
    pd.testing.assert_frame_equal(p0, p1)  # same NSGA-II run
    sel = section(**rough)
    x0 = np.array([[o0["design"][k] for k in DESIGN_VARIABLES]], float)
    x1 = np.array([[o1["design"][k] for k in DESIGN_VARIABLES]], float)
    v0, _ = _front_scalarization(p0, o0, x0, sel)
    v1, f1 = _front_scalarization(p1, o1, x1, sel)
    assert independent_constraints_hold(x1).all()
    assert v1 <= v0
    if sel.selection == "f1_bound":
        assert f1[0] <= sel.bound
    assert o1["polish"]["method"] == method
    if o1["polish"]["improved"]:
        assert v1 < v0 and not np.array_equal(x0, x1)
    else:
        np.testing.assert_array_equal(x0, x1)
    assert o1["polish"]["scalarization_after"] == pytest.approx(v1, abs=1e-9)
    assert o0["polish"]["improved"] is False


def test_slsqp_polish_improves_a_rough_knee_point():
    rough = dict(pop_size=20, n_gen=8, seed=3)
    _, o = optimize(models(), section(polish="slsqp", **rough), CTX)
    assert o["polish"]["improved"] is True
    assert o["polish"]["scalarization_after"] < o["polish"]["scalarization_before"]
    assert o["design"]["n"] == 3
    assert o["polish"]["n_levels_tried"] == [3, 2, 4]  # the chosen level, then its neighbours


def test_no_feasible_point_gives_the_least_infeasible_front():
    # max_rms = 26 + 10 u_Dz > 25 everywhere; least violation at Dz = its lower bound
    pareto, optimum = optimize(models(rms_offset=26.0), section(), CTX)
    assert optimum["feasible_found"] is False
    assert optimum["feasible_pred"] is False
    assert len(pareto) >= 1 and not pareto["feasible_pred"].any()
    assert (pareto["constraint_violation"] > 0).all()
    assert optimum["selection_details"]["method"] == "least_infeasible"
    x = np.array([[optimum["design"][k] for k in DESIGN_VARIABLES]], float)
    assert scaled(x)[0, DZ_COL] < 0.02
    L2 = crank_length_of(x, P)[0]
    assert 0.13 <= L2 <= 0.19  # the satisfiable constraints are met
    assert optimum["polish"]["improved"] is False
    json.dumps(optimum, allow_nan=False)


def test_without_a_max_rms_metamodel_the_rms_constraint_is_skipped_and_said_so():
    pareto, optimum = optimize(models(rms=False), section(), CTX)
    assert optimum["constraints"]["rms"].startswith("skipped")
    assert optimum["max_rms_pred"] is None
    assert pareto["max_rms_pred"].isna().all()
    assert_near_true_front(pareto, true_pareto_set(rms=False))
    U = scaled(pareto[list(DESIGN_VARIABLES)].to_numpy(float))
    assert U[:, DZ_COL].max() > 0.7  # beyond the limit the RMS constraint would impose
    assert independent_constraints_hold(pareto, rms=False).all()


def test_same_seed_same_result():
    sec = section(pop_size=24, n_gen=20)
    p1, o1 = optimize(models(), sec, CTX)
    p2, o2 = optimize(models(), sec, CTX)
    pd.testing.assert_frame_equal(p1, p2)
    o1["nsga2"].pop("time_s"), o2["nsga2"].pop("time_s")
    assert o1 == o2
    p3, _ = optimize(models(), section(pop_size=24, n_gen=20, seed=12), CTX)
    assert not p1[["L1", "L3"]].equals(p3[["L1", "L3"]])


def test_pooled_runs_keep_every_runs_extremes_in_a_front_of_the_usual_size():
    sec = section(pop_size=24, n_gen=20, restarts=3)
    study = SurrogateStudy(models(), CTX)
    X, F, G, stats = pooled_nsga2(study, sec)
    idx, feasible = extract_front(X, F, G)
    assert feasible and len(idx) <= 24
    runs = [run_nsga2(study, sec.model_copy(update={"seed": 11 + r})) for r in range(3)]
    fronts = []
    for Xr, Fr, Gr, _ in runs:
        ir, _ = extract_front(Xr, Fr, Gr)
        fronts.append(Fr[ir])
        assert np.all(F[idx].min(axis=0) <= Fr[ir].min(axis=0))  # no run's best f1 or f2 is lost
    assert sum(len(f) for f in fronts) > 24 and len(idx) == 24  # thinned to pop_size
    assert stats["restarts"] == 3 and stats["n_evals"] == sum(r[3]["n_evals"] for r in runs)
    assert [r["seed"] for r in stats["runs"]] == [11, 12, 13]
    # one run is NSGA-II itself
    one, ref = pooled_nsga2(study, section(pop_size=24, n_gen=20, restarts=1)), runs[0]
    np.testing.assert_array_equal(one[0], ref[0])
    np.testing.assert_array_equal(one[1], ref[1])


def test_pooled_runs_in_worker_processes_give_the_same_front():
    study = SurrogateStudy(models(), CTX)
    here = pooled_nsga2(study, section(pop_size=24, n_gen=20, restarts=3, n_jobs=1))
    workers = pooled_nsga2(study, section(pop_size=24, n_gen=20, restarts=3, n_jobs=2))
    for a, b in zip(here[:3], workers[:3]):
        np.testing.assert_array_equal(a, b)


def test_missing_objective_metamodel_says_what_to_do():
    with pytest.raises(StageError, match="fit.responses"):
        optimize({"f1": Quadratic(A)}, section(), CTX)


def test_a_polish_that_ends_infeasible_is_rejected():
    # An RMS constraint so weakly scaled that Nelder-Mead's penalty cannot hold it: the polished
    # points violate it, so the NSGA-II point must be kept unchanged.
    m = models()
    m["max_rms"] = LinearRMS(offset=25.0 - 0.5e-6, slope=1e-6)  # still u_Dz <= 1/2
    sel = dict(pop_size=20, n_gen=8, seed=3, selection="weighted", weights=(0.1, 0.9))
    _, o0 = optimize(m, section(polish="none", **sel), CTX)
    _, o1 = optimize(m, section(polish="nelder-mead", **sel), CTX)
    assert o1["polish"]["improved"] is False
    assert "infeasible" in o1["polish"]["message"]
    assert o1["design"] == o0["design"]
    x = np.array([[o1["design"][k] for k in DESIGN_VARIABLES]], float)
    assert scaled(x)[0, DZ_COL] <= 0.5


def test_a_continuation_from_the_last_front_stays_on_the_known_pareto_set(default_run):
    """refine's reoptimisation: NSGA-II from the front (padded with random designs), a quarter of the generations."""
    from pipeline.moo.nsga import initial_population

    m, pareto, _ = default_run
    front = pareto[list(DESIGN_VARIABLES)].to_numpy(float)
    X0 = initial_population(front[:7], 20, CTX.space, seed=3)
    assert X0.shape == (20, 5)
    np.testing.assert_array_equal(X0[:7], front[:7])
    assert np.all((X0 >= CTX.lower) & (X0 <= CTX.upper)) and np.all(X0[:, N_COL] == np.round(X0[:, N_COL]))
    again, optimum = optimize(m, section(), CTX, start=front, n_gen=25)
    assert optimum["nsga2"]["n_gen"] == 25 and optimum["nsga2"]["start"].startswith(f"{len(front)} given designs")
    assert_near_true_front(again, true_pareto_set())
