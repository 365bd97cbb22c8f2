"""The verify stage with the real model on a reduced study (20 degC x 2, 3 Hz).

Expected values come from the per-condition rows and from the definitions
(f1 = mean + 3 population std of the RMS, f2 = max side force, improvement =
(baseline - value) / baseline * 100), not from the stage's own table.
"""
import numpy as np
import pandas as pd
import pytest

from pipeline.config import ModelContext, parse_config
from pipeline.model.parameters import BASELINE_DESIGN, DESIGN_VARIABLES, PAPER_OPTIMUM_DESIGN
from pipeline.stages.verify import verify

CFG = parse_config({"study": {"temperatures_C": [20], "frequencies_Hz": [2, 3]}})
CTX = ModelContext(CFG)
OPT = {"L1": 0.50, "L3": 0.30, "Dz": 0.005, "Dd": 0.010, "n": 2}
PARETO = pd.DataFrame([
    {**OPT, "L2": np.nan, "f1_pred": 1.0, "f2_pred": 3000.0, "max_rms_pred": 1.0, "feasible_pred": True},
    {"L1": 0.45, "L3": 0.25, "Dz": 0.004, "Dd": 0.006, "n": 4, "L2": np.nan, "f1_pred": 1.5, "f2_pred": 2500.0,
     "max_rms_pred": 1.2, "feasible_pred": True},
])
OPTIMUM = {"design": OPT, "f1_pred": 1.0, "f2_pred": 3000.0, "max_rms_pred": 1.0}


@pytest.fixture(scope="module")
def verified():
    return verify(PARETO, OPTIMUM, CFG.verify, CTX)


def test_one_row_per_design_with_roles(verified):
    table, conditions = verified
    assert list(table["role"]) == ["optimum", "baseline", "paper_optimum", "pareto", "pareto"]
    base = table[table["role"] == "baseline"].iloc[0]
    assert {k: base[k] for k in DESIGN_VARIABLES} == pytest.approx(BASELINE_DESIGN)
    paper = table[table["role"] == "paper_optimum"].iloc[0]
    assert {k: paper[k] for k in DESIGN_VARIABLES} == pytest.approx(PAPER_OPTIMUM_DESIGN)
    assert table.loc[table["role"].isin(["baseline", "paper_optimum"]), ["f1_pred", "f2_pred"]].isna().all().all()
    assert (table["status"] == "ok").all()
    assert sorted(conditions["role"].unique()) == ["baseline", "optimum", "paper_optimum"]
    assert len(conditions) == 3 * len(CTX.study.conditions)


def test_objectives_agree_with_the_condition_rows(verified):
    table, conditions = verified
    for role in ("optimum", "baseline", "paper_optimum"):
        row = table[table["role"] == role].iloc[0]
        c = conditions[conditions["role"] == role]
        assert (c["design_id"] == row["design_id"]).all()
        assert row["f2"] == c["max_side_force"].max()
        rms = c["rms_acceleration"].to_numpy()
        assert row["f1"] == pytest.approx(rms.mean() + 3.0 * rms.std(ddof=0), rel=1e-12)
        assert row["max_rms"] == rms.max()


def test_a_repeated_design_is_verified_identically(verified):
    table, _ = verified
    opt, first = table.iloc[0], table.iloc[3]  # the optimum is also the first Pareto point
    for col in ("f1", "f2", "max_rms", "L2", "feasible"):
        assert opt[col] == first[col]


def test_relative_errors_and_improvement_signs(verified):
    table, _ = verified
    for r in ("f1", "f2"):
        np.testing.assert_allclose(table[f"rel_error_{r}"], (table[f"{r}_pred"] - table[r]) / table[r])
        base = table.loc[table["role"] == "baseline", r].iloc[0]
        imp = table[f"improvement_{r}_percent"].to_numpy()
        np.testing.assert_allclose(imp, (base - table[r]) / base * 100.0)
        lower = table[r].to_numpy() < base
        assert (imp[lower] > 0).all() and (imp[~lower] <= 0).all()
    base = table[table["role"] == "baseline"].iloc[0]
    assert base["improvement_f1_percent"] == 0.0 and base["improvement_f2_percent"] == 0.0
    # the paper's optimum is much softer than the baseline: a lower peak side force at 2-3 Hz
    paper = table[table["role"] == "paper_optimum"].iloc[0]
    assert paper["f2"] < base["f2"] and paper["improvement_f2_percent"] > 0


def test_feasibility_uses_the_full_model_and_the_L2_limits(verified):
    table, _ = verified
    # the paper's own baseline sits just under the 0.13 m L2 limit (MODEL.md section 8)
    base = table[table["role"] == "baseline"].iloc[0]
    assert base["L2"] == pytest.approx(0.12991, abs=1e-5)
    assert not base["feasible"]
    expected = ((table["max_rms"] <= CTX.study.rms_limit) & (table["L2"] >= 0.13) & (table["L2"] <= 0.19)
                & (table["status"] == "ok"))
    assert (table["feasible"] == expected).all()


def test_without_the_front_only_three_designs_run():
    section = CFG.verify.model_copy(update={"verify_front": False})
    table, conditions = verify(PARETO, OPTIMUM, section, CTX)
    assert list(table["role"]) == ["optimum", "baseline", "paper_optimum"]
    assert len(conditions) == 3 * len(CTX.study.conditions)
