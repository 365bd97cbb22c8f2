"""The terrain study as a problem (isu-terrain): its evaluate against evaluate_terrain, its composition, its config."""
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.cli import main
from pipeline.config import ConfigError, load_config, parse_config
from pipeline.model.parameters import BASELINE_DESIGN, PAPER_OPTIMUM_DESIGN
from pipeline.model.terrain import TerrainSettings, TerrainStudySettings, evaluate_terrain
from pipeline.problem import Problem, exact_ok
from pipeline.problems import problem_of

ROOT = Path(__file__).resolve().parents[2]
#: A small study: one speed, two temperatures, two roads, short runs (the seconds of a unit test).
SMALL = {"problem": "isu-terrain", "terrain": {"speeds_m_s": [10], "temperatures_C": [20, 120], "seeds": [1, 2],
                                              "t_settle_s": 2.0, "t_window_s": 4.0}}
SHORT_ARM = {"L1": 0.15, "L3": 0.23, "Dz": 0.003, "Dd": 0.005, "n": 3}  # L1 below the arm's reach: not representable


@pytest.fixture(scope="module")
def small():
    problem = problem_of(parse_config(SMALL, default_name="t"))
    X = problem.space.array(pd.DataFrame([BASELINE_DESIGN, PAPER_OPTIMUM_DESIGN, SHORT_ARM]))
    return problem, X, problem.evaluate(X, [10, 11, 12])


def test_is_a_problem_with_the_sinusoid_space_and_l2_limit(small):
    problem, X, _ = small
    assert isinstance(problem, Problem)
    assert problem.space.names == ("L1", "L3", "Dz", "Dd", "n") and problem.space.integer_names == ("n",)
    assert [o.name for o in problem.objectives] == ["f1", "f2"]
    (lim,) = problem.limits
    assert lim.name == "L2" and lim.exact and (lim.lower, lim.upper) == (0.13, 0.19)
    assert problem.condition_labels() == ["aw_T20_v10", "aw_T120_v10"]
    # the baseline's L2 (0.12991 m) is just under the limit, as in the sinusoid study (MODEL.md 8)
    assert list(exact_ok(problem, X[:2])) == [False, True]


def test_evaluate_agrees_with_evaluate_terrain(small):
    """The same numbers by the model's own entry point, with settings built by hand, not from the config."""
    problem, X, ev = small
    settings = TerrainStudySettings(road_class="D", speeds=(10.0,), temperatures_C=(20.0, 120.0), seeds=(1, 2))
    ref = evaluate_terrain(X, settings, problem.params, terrain=TerrainSettings(t_settle=2.0, t_window=4.0))
    r = ev.responses
    assert list(r["sample_id"]) == [10, 11, 12]
    np.testing.assert_allclose(r["f1"], ref.f1, rtol=1e-12, equal_nan=True)
    np.testing.assert_allclose(r["f2"], ref.f2, rtol=1e-12, equal_nan=True)
    np.testing.assert_allclose(r[["aw_T20_v10", "aw_T120_v10"]], ref.weighted_rms, rtol=1e-12, equal_nan=True)
    assert list(r["feasible"]) == list(ref.feasible)
    np.testing.assert_allclose(r["L2"], ref.L2, rtol=1e-12, equal_nan=True)
    d = ev.details
    assert len(d) == 3 * 2 * 2 and list(d.columns[:3]) == ["sample_id", "condition_id", "road_id"]
    np.testing.assert_allclose(d["weighted_rms_acceleration"], ref.runs.weighted_rms_acceleration, rtol=1e-12,
                               equal_nan=True)


def test_composition_reproduces_the_objectives(small):
    problem, _, ev = small
    ok = ev.responses[ev.responses["status"] == "ok"]
    for name in ("f1", "f2"):
        comp = problem.composition(name)
        cols = [comp.prefix + s for s in problem.condition_suffixes()]
        np.testing.assert_allclose(comp(ok[cols].to_numpy(float)), ok[name], rtol=1e-12)
    # by hand: mu + 3 sigma (population) of two values, and the larger side force
    a = ok[["aw_T20_v10", "aw_T120_v10"]].to_numpy(float)
    np.testing.assert_allclose(ok["f1"], a.mean(axis=1) + 3 * np.abs(a[:, 0] - a[:, 1]) / 2, rtol=1e-12)
    assert problem.composition("L2") is None


def test_unrepresentable_design_fails_with_a_reason_not_a_silent_nan(small):
    _, _, ev = small
    bad = ev.responses.iloc[2]
    assert bad["status"] == "failed" and bad["reason"] == "invalid_design" and "L1 must exceed" in bad["message"]
    assert np.isnan(bad["f1"]) and not bad["feasible"]
    assert (ev.details.loc[ev.details["sample_id"] == 12, "status"] == "failed").all()
    good = ev.responses.iloc[:2]
    assert (good["status"] == "ok").all() and (good["reason"] == "").all() and np.isfinite(good["f1"]).all()


def test_verify_adds_the_ride_limiting_speed():
    cfg = parse_config({**SMALL, "terrain": {**SMALL["terrain"], "seeds": [1], "limit_speeds_m_s": [4, 8, 12]}},
                       default_name="t")
    problem = problem_of(cfg)
    ev = problem.evaluate(problem.space.array(BASELINE_DESIGN), [0], verify=True)
    row = ev.responses.iloc[0]
    assert set(problem.verify_columns) <= set(ev.responses.columns)
    assert (np.isfinite(row["ride_limit_m_s"]) and 4 <= row["ride_limit_m_s"] <= 12) or row["ride_limit_note"]


def test_the_terrain_config_validates():
    cfg = load_config(ROOT / "configs" / "terrain.yaml")
    assert cfg.problem == "isu-terrain" and cfg.run.name == "terrain" and cfg.sample.n_samples == 380
    s = cfg.terrain.settings()
    assert (s.road_class, s.speeds, s.temperatures_C, s.seeds) == ("D", (5.0, 10.0, 15.0), (20.0, 70.0, 120.0),
                                                                  (1, 2, 3))
    assert len(problem_of(cfg).condition_labels()) == 9
    with pytest.raises(ConfigError, match="max_rms"):  # the sinusoid's constraint response is not this problem's
        parse_config({"problem": "isu-terrain", "fit": {"responses": ["f1", "max_rms"]}})


@pytest.mark.parametrize("setting, words", [("terrain.road_class=Z", ["terrain", "road class 'Z'", "A, B"]),
                                            ("terrain.speeds_m_s=[5,-10]", ["speeds", "> 0"]),
                                            ("terrain.t_window_s=0", ["t_window_s", "greater than 0"])])
def test_a_bad_terrain_value_is_one_line_exit_2(capsys, setting, words):
    code = main(["sample", "--config", str(ROOT / "configs" / "terrain.yaml"), "--set", setting])
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    for w in words:
        assert w in lines[0], lines[0]
