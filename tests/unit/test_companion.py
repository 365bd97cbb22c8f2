"""A companion run (``run.companion``): the runner reads its artifacts and reruns a stage when they change,
appear or go; the ISU's table of both studies against the model's own entry points."""
import json
from pathlib import Path

import numpy as np
import pytest

from pipeline import graph
from pipeline.artifacts import RunFolder
from pipeline.config import ConfigError, load_config, parse_config
from pipeline.model.parameters import BASELINE_DESIGN, DESIGN_VARIABLES, PAPER_OPTIMUM_DESIGN
from pipeline.model.study import evaluate_designs
from pipeline.model.terrain import evaluate_terrain
from pipeline.problems import problem_of
from pipeline.problems.isu.companion import both_studies, display_table, missing_note
from pipeline.runner import run_stage, up_to_date

ROOT = Path(__file__).resolve().parents[2]
SHORT_ARM = {"L1": 0.15, "L3": 0.23, "Dz": 0.003, "Dd": 0.005, "n": 3}  # L1 below the arm's reach: not representable


def _configs(tmp_path):
    own = load_config(ROOT / "configs" / "constr-mi.yaml",
                      [f"run.data_dir={tmp_path}", "run.name=own", "run.companion=other"])
    other = load_config(ROOT / "configs" / "constr-mi.yaml", [f"run.data_dir={tmp_path}", "run.name=other"])
    return own, other


def test_a_stage_reading_a_companion_is_out_of_date_when_its_artifact_appears_changes_is_damaged_or_goes(tmp_path):
    own, other = _configs(tmp_path)
    mine, theirs = RunFolder(own), RunFolder(other)
    mine.write("optimum.json", {"design": {"x1": 0.5, "x2": 2.0, "n": 1}}, "refine")
    key = "companion:optimum.json"

    def recorded():
        return json.loads(mine.manifest_path.read_text())["artifacts"]["companion.csv"]["inputs"].get(key)

    run_stage("trajectories", own, log=lambda m: None)
    assert up_to_date("trajectories", mine) and recorded() is None  # no companion run yet
    theirs.write("optimum.json", {"design": {"x1": 0.1}}, "refine")
    assert not up_to_date("trajectories", mine)  # it appeared
    run_stage("trajectories", own, log=lambda m: None)
    assert up_to_date("trajectories", mine) and recorded() == theirs.content("optimum.json")
    theirs.write("optimum.json", {"design": {"x1": 0.2}}, "refine")
    assert not up_to_date("trajectories", mine)  # it changed
    run_stage("trajectories", own, log=lambda m: None)
    assert up_to_date("trajectories", mine)
    (theirs.path / "optimum.json").write_text('{"design": {"x1": 0.3}}')  # edited by hand: not what refine wrote
    assert mine.companion_content("optimum.json") is None and not up_to_date("trajectories", mine)
    run_stage("trajectories", own, log=lambda m: None)
    assert up_to_date("trajectories", mine) and recorded() is None
    (theirs.path / "optimum.json").unlink()
    assert up_to_date("trajectories", mine)  # gone, as when last read: nothing to redo
    # a run without a companion never reads one
    alone = load_config(ROOT / "configs" / "constr-mi.yaml", [f"run.data_dir={tmp_path}", "run.name=alone"])
    assert RunFolder(alone).companion_content("optimum.json") is None


def test_only_the_stages_that_declare_it_read_a_companion():
    readers = [n.name for n in graph.GRAPH if n.companion]
    assert readers == ["trajectories"] and graph.node("trajectories").companion == ("optimum.json",)
    assert "companion.csv" in graph.node("report").inputs


def test_a_run_cannot_be_its_own_companion():
    with pytest.raises(ConfigError, match=r"run.companion='paper' names this run itself.*allowed"):
        load_config(ROOT / "configs" / "paper.yaml", ["run.companion=paper"])
    with pytest.raises(ConfigError, match=r"run.companion='solo' names this run itself"):
        parse_config({"run": {"companion": "solo"}}, default_name="solo")


@pytest.fixture(scope="module")
def small_table():
    """Both studies shrunk to seconds: the sinusoid at one condition, the terrain at two, short runs."""
    cfg = parse_config({"problem": "isu-terrain", "run": {"name": "t", "companion": "s"},
                        "study": {"temperatures_C": [20], "frequencies_Hz": [2]},
                        "terrain": {"speeds_m_s": [10], "temperatures_C": [20, 120], "seeds": [1],
                                    "t_settle_s": 2.0, "t_window_s": 4.0}}, default_name="t")
    problem = problem_of(cfg)
    own = {"design": dict(PAPER_OPTIMUM_DESIGN, Dz=0.0035)}
    companion = {"design": dict(SHORT_ARM)}
    return cfg, problem, both_studies(problem, own, companion)


def test_both_studies_are_the_models_own_entry_points_values(small_table):
    cfg, problem, table = small_table
    assert list(table["design"]) == ["baseline", "paper_optimum", "terrain_recommendation",
                                     "sinusoid_recommendation"]
    X = table[list(DESIGN_VARIABLES)].to_numpy(float)
    assert dict(zip(DESIGN_VARIABLES, X[0])) == pytest.approx(dict(BASELINE_DESIGN))
    sine = evaluate_designs(X, cfg.study.settings(), problem.params, eos=problem.eos,
                            ride_settings=cfg.model.ride.settings())
    terrain = evaluate_terrain(X, cfg.terrain.settings(), problem.params, terrain=cfg.terrain.numerics())
    ok = table["sinusoid_status"].to_numpy() == "ok"
    assert list(ok) == [True, True, True, False]  # the short arm: a result with a status, not a bare NaN
    np.testing.assert_allclose(table["sinusoid_f1"][ok], sine.f1[ok], rtol=1e-12)
    np.testing.assert_allclose(table["sinusoid_f2"][ok], sine.f2[ok], rtol=1e-12)
    np.testing.assert_allclose(table["terrain_f1"][ok], terrain.f1[ok], rtol=1e-12)
    np.testing.assert_allclose(table["terrain_f2"][ok], terrain.f2[ok], rtol=1e-12)
    assert table.loc[3, "terrain_status"] == "failed" and table.loc[3, "terrain_message"]
    # the baseline's L2 (0.12991 m) is under 0.13 in both studies
    assert not table.loc[0, "sinusoid_feasible"] and not table.loc[0, "terrain_feasible"]
    assert table.loc[3, "source"] == f"{cfg.run.data_dir}/s/optimum.json"


def test_the_reports_view_marks_failed_and_infeasible_designs(small_table):
    _, problem, table = small_table
    view = display_table(table)
    assert view.loc[3, "sinusoid f1 [m/s^2]"] == "failed"
    assert view.loc[0, "infeasible in"] == "sinusoid study, terrain study"
    assert view.loc[2, "Dz [mm]"] == pytest.approx(3.5)
    assert missing_note(problem, table) is None
    note = missing_note(problem, table[table["design"] != "sinusoid_recommendation"])
    assert "`data/s` has no whole optimum.json" in note


def test_an_incomplete_companion_design_is_one_error_naming_its_file(small_table):
    from pipeline.errors import StageError
    from pipeline.problems.isu.companion import designs_to_compare

    _, problem, _ = small_table
    with pytest.raises(StageError, match=r"data/s/optimum.json has no complete 'design'"):
        designs_to_compare(problem, {"design": dict(PAPER_OPTIMUM_DESIGN)}, {"design": {"L1": 0.5}})
