"""The verify stage with the real model on a reduced study (20 degC x 2, 3 Hz).

The study reads from rest (``study.orbit: from_rest``, the paper's reading) so that the solve_ivp
reference, which starts from rest, checks the table's objectives independently; the stage still runs
every start of the grid, and the last tests check the worst reading of the same designs.

Expected values are independent of the stage's own table: objectives from the
per-condition rows and the definitions worked out by hand for this study's two
conditions (f1 = mean + 3 population std of the two RMS values a >= b: the
mean is (a + b) / 2 and the deviation (a - b) / 2, so f1 = 2a - b; f2 = max
side force); relative errors from predictions chosen as known
multiples of the ``solve_ivp`` reference model's objectives
(:mod:`pipeline.model.ride_scipy`), so the answer is a round number;
improvements ((baseline - value) / baseline * 100) and feasibility from that
reference and from hand-computed crank lengths.
"""
import numpy as np
import pandas as pd
import pytest

from pipeline.problems import problem_of
from pipeline.config import parse_config
from pipeline.model.parameters import BASELINE_DESIGN, DESIGN_VARIABLES, PAPER_OPTIMUM_DESIGN
from pipeline.model.ride_scipy import simulate_scipy
from pipeline.stages.verify import verify

# The RMS limit lowered from the paper's 25 m/s^2 so that this reduced study's RMS values
# (1-4 m/s^2 at 0.05 m amplitude) fall on both sides of it.
RMS_LIMIT = 2.5
STUDY = {"temperatures_C": [20], "frequencies_Hz": [2, 3], "rms_limit_m_s2": RMS_LIMIT}
CFG = parse_config({"study": {**STUDY, "orbit": "from_rest"}})
CTX = problem_of(CFG)
OPT = {"L1": 0.50, "L3": 0.30, "Dz": 0.005, "Dd": 0.010, "n": 2}
SOFT = {"L1": 0.45, "L3": 0.25, "Dz": 0.004, "Dd": 0.006, "n": 4}
MATCHED = {"L1": 0.45, "L3": 0.25, "Dz": 0.003, "Dd": 0.005, "n": 3}  # the baseline damper on a longer arm
STIFF = {"L1": 0.45, "L3": 0.25, "Dz": 0.0025, "Dd": 0.005, "n": 3}  # smaller orifices: a harder ride
LONG = {"L1": 0.60, "L3": 0.36, "Dz": 0.003, "Dd": 0.005, "n": 3}  # the L1 bound: L2 above 0.19 m
OPTIMUM = {"design": OPT, "f1_pred": 1.0, "f2_pred": 3000.0, "max_rms_pred": 1.0}
ROLES = ["optimum", "baseline", "paper_optimum"] + ["pareto"] * 6
# The compiled model and solve_ivp agree to ~6e-5 relative on these designs.
REF_RTOL = 1e-3


def _f1_of_two(rms):
    """f1 of the two conditions' RMS values a >= b, by hand: (a + b) / 2 + 3 (a - b) / 2 = 2a - b."""
    assert len(rms) == 2
    return 2 * max(rms) - min(rms)


def _reference(design):
    """f1, f2 and max RMS of a design from the solve_ivp reference model."""
    runs = [simulate_scipy([design[k] for k in DESIGN_VARIABLES], c.temperature_C, c.frequency_Hz,
                           c.amplitude_m, CTX.params, eos=CTX.eos) for c in CTX.study.conditions]
    assert all(r["status"] == "ok" for r in runs)
    rms = np.array([r["rms_acceleration"] for r in runs])
    return {"f1": _f1_of_two(rms), "f2": max(r["max_side_force"] for r in runs),
            "max_rms": rms.max()}


@pytest.fixture(scope="module")
def reference():
    return {"baseline": _reference(BASELINE_DESIGN), "stiff": _reference(STIFF), "long": _reference(LONG)}


def _pareto(reference):
    """The front to verify: the baseline again and STIFF carry predictions that are known
    multiples of the reference (f1 x 1.25, f2 x 0.5, max RMS x 1.1; f1 x 0.8, f2 x 2)."""
    base, stiff = reference["baseline"], reference["stiff"]
    rows = [
        {**OPT, "f1_pred": 1.0, "f2_pred": 3000.0, "max_rms_pred": 1.0},
        {**SOFT, "f1_pred": 1.5, "f2_pred": 2500.0, "max_rms_pred": 1.2},
        {**BASELINE_DESIGN, "f1_pred": 1.25 * base["f1"], "f2_pred": 0.5 * base["f2"],
         "max_rms_pred": 1.1 * base["max_rms"]},
        {**MATCHED, "f1_pred": 3.0, "f2_pred": 4000.0, "max_rms_pred": 2.0},
        {**STIFF, "f1_pred": 0.8 * stiff["f1"], "f2_pred": 2.0 * stiff["f2"], "max_rms_pred": 4.0},
        {**LONG, "f1_pred": 3.0, "f2_pred": 2000.0, "max_rms_pred": 2.0},
    ]
    return pd.DataFrame([{**r, "L2": np.nan, "feasible_pred": True} for r in rows])


@pytest.fixture(scope="module")
def verified(reference):
    return verify(_pareto(reference), OPTIMUM, CFG.verify, CTX)


def _row(table, i):
    assert table.at[i, "role"] == ROLES[i]
    return table.iloc[i]


def test_one_row_per_design_with_roles(verified):
    table, conditions = verified
    assert list(table["role"]) == ROLES
    base = table[table["role"] == "baseline"].iloc[0]
    assert {k: base[k] for k in DESIGN_VARIABLES} == pytest.approx(BASELINE_DESIGN)
    paper = table[table["role"] == "paper_optimum"].iloc[0]
    assert {k: paper[k] for k in DESIGN_VARIABLES} == pytest.approx(PAPER_OPTIMUM_DESIGN)
    assert table.loc[table["role"].isin(["baseline", "paper_optimum"]), ["f1_pred", "f2_pred"]].isna().all().all()
    assert (table["status"] == "ok").all()
    assert sorted(conditions["role"].unique()) == ["baseline", "optimum", "paper_optimum"]
    _one_row_per_orbit(conditions)


def _one_row_per_orbit(conditions):
    """Every condition of each role: orbits ranked by RMS, exactly one reached from rest, basin shares
    summing to 1 (no start fails at 0.05 m in these designs)."""
    for (role, j), c in conditions.groupby(["role", "condition_id"]):
        assert list(c["orbit_id"]) == list(range(len(c))), (role, j)
        assert (np.diff(c["rms_acceleration"].to_numpy()) < 0).all()
        assert c["from_rest"].sum() == 1 and c["basin_share"].sum() == pytest.approx(1.0)
    assert len(conditions.groupby(["role", "condition_id"])) == 3 * len(CTX.study.conditions)


def test_objectives_agree_with_the_condition_rows(verified):
    table, conditions = verified
    for role in ("optimum", "baseline", "paper_optimum"):
        row = table[table["role"] == role].iloc[0]
        c = conditions[conditions["role"] == role]
        assert (c["design_id"] == row["design_id"]).all()
        c = c[c["from_rest"]]  # the reading of the table
        assert row["f2"] == c["max_side_force"].max()
        rms = c["rms_acceleration"].to_numpy()
        assert row["f1"] == pytest.approx(_f1_of_two(rms), rel=1e-12)
        assert row["max_rms"] == rms.max()


def test_objectives_agree_with_the_scipy_reference(verified, reference):
    table, _ = verified
    for i, name in ((1, "baseline"), (7, "stiff"), (8, "long")):
        row = _row(table, i)
        for r in ("f1", "f2", "max_rms"):
            assert row[r] == pytest.approx(reference[name][r], rel=REF_RTOL), (name, r)


def test_a_repeated_design_is_verified_identically(verified):
    table, _ = verified
    # the optimum is also the first Pareto point, the baseline the third
    for a, b in ((0, 3), (1, 5)):
        for col in ("f1", "f2", "max_rms", "L2", "feasible"):
            assert table.iloc[a][col] == table.iloc[b][col]


def test_relative_errors_are_pred_minus_actual_over_actual(verified):
    table, _ = verified
    # The predictions were set to known multiples k of the reference value, so
    # rel_error = (k a - a) / a = k - 1. A sign slip ((actual - pred) / actual) would
    # give 1 - k; normalising by the prediction, (k - 1) / k.
    #   baseline again: f1 k = 1.25 -> +0.25 (slip -0.25, by pred +0.20);
    #                   f2 k = 0.5  -> -0.50 (slip +0.50, by pred -1.00); max RMS k = 1.1 -> +0.10
    #   STIFF:          f1 k = 0.8  -> -0.20 (slip +0.20, by pred -0.25);
    #                   f2 k = 2    -> +1.00 (slip -1.00, by pred +0.50)
    tol = 1.25 * REF_RTOL
    base_again, stiff = _row(table, 5), _row(table, 7)
    assert base_again["rel_error_f1"] == pytest.approx(0.25, abs=tol)
    assert base_again["rel_error_f2"] == pytest.approx(-0.50, abs=tol)
    assert base_again["rel_error_max_rms"] == pytest.approx(0.10, abs=tol)
    assert stiff["rel_error_f1"] == pytest.approx(-0.20, abs=tol)
    assert stiff["rel_error_f2"] == pytest.approx(1.00, abs=2 * tol)
    # no prediction, no error
    for i in (1, 2):
        assert np.isnan(_row(table, i)[["rel_error_f1", "rel_error_f2", "rel_error_max_rms"]].to_numpy(float)).all()


def test_improvements_against_the_reference_baseline(verified, reference):
    table, _ = verified
    b, s, lg = reference["baseline"], reference["stiff"], reference["long"]
    stiff, long_, base, base_again = _row(table, 7), _row(table, 8), _row(table, 1), _row(table, 5)
    # (baseline - value) / baseline * 100 from the reference's objectives:
    #   STIFF f1: (3.3075 - 6.1329) / 3.3075 * 100 = -85.42 %  (worse; by the value: -46.07 %)
    #   STIFF f2: (5428.55 - 5922.20) / 5428.55 * 100 = -9.09 %
    #   LONG  f1: (3.3075 - 3.2970) / 3.3075 * 100 = +0.32 %
    #   LONG  f2: (5428.55 - 2193.85) / 5428.55 * 100 = +59.59 %  (the longer arm halves the side force)
    cases = [(stiff, "f1", s, -85.42), (stiff, "f2", s, -9.09), (long_, "f1", lg, 0.32), (long_, "f2", lg, 59.59)]
    for row, r, ref, by_hand in cases:
        expected = (b[r] - ref[r]) / b[r] * 100.0
        assert expected == pytest.approx(by_hand, abs=0.01)
        assert row[f"improvement_{r}_percent"] == pytest.approx(expected, abs=0.02), (row["L1"], r)
    for row in (base, base_again):
        assert row["improvement_f1_percent"] == 0.0 and row["improvement_f2_percent"] == 0.0
    for r in ("f1", "f2"):  # positive exactly where lower than the baseline
        imp = table[f"improvement_{r}_percent"].to_numpy()
        lower = table[r].to_numpy() < base[r]
        assert (imp[lower] > 0).all() and (imp[~lower] <= 0).all()
    # the paper's optimum is much softer than the baseline: a lower peak side force at 2-3 Hz
    paper = _row(table, 2)
    assert paper["f2"] < base["f2"] and paper["improvement_f2_percent"] > 0


# Crank lengths by hand, L2 = N L1 cos(theta_ST) / (P_ni A_o cos(theta_FJ / 2)), N = 29400 N,
# P_ni A_o = 145e5 * 6.4e-3 = 92800 N, theta_ST = asin(0.163 / L1), theta_FJ = theta_ST + asin(0.200 / L1):
#   L1 0.40: 0.41971 + 0.52360 rad -> 11760 * 0.91321 / (92800 * 0.89082) = 0.12991 m (under 0.13)
#   L1 0.45: 0.37065 + 0.46055 rad -> 0.14525 m;  L1 0.50: 0.33207 + 0.41152 rad -> 0.16073 m
#   L1 0.5282 (paper's optimum): 0.16951 m
#   L1 0.60: 0.27512 + 0.33984 rad -> 17640 * 0.96239 / (92800 * 0.95310) = 0.19194 m (over 0.19)
# Feasible = every condition ran, every condition's RMS <= 2.5 m/s^2, 0.13 <= L2 <= 0.19 m.
FEASIBILITY = [  # (L2 by hand [m], feasible, why)
    (0.16073, True, "optimum: max RMS 0.91"),
    (0.12991, False, "baseline: L2 under 0.13 m although its max RMS 2.30 passes"),
    (0.16951, True, "paper's optimum: max RMS 0.74"),
    (0.16073, True, "the optimum again"),
    (0.14525, True, "SOFT: max RMS 0.76"),
    (0.12991, False, "the baseline again"),
    (0.14525, True, "MATCHED: max RMS 2.31 passes although f1 3.30 > 2.5; the limit is per condition"),
    (0.14525, False, "STIFF: max RMS 4.13 over the limit"),
    (0.19194, False, "LONG: L2 over 0.19 m although its max RMS 2.31 passes"),
]


def test_feasibility_uses_the_full_model_and_the_L2_limits(verified, reference):
    table, _ = verified
    np.testing.assert_allclose(table["L2"], [f[0] for f in FEASIBILITY], rtol=5e-5)
    # the premises of the list: which side of the limit each deciding RMS is on
    assert reference["baseline"]["max_rms"] < RMS_LIMIT < reference["baseline"]["f1"]
    assert reference["long"]["max_rms"] < RMS_LIMIT
    assert reference["stiff"]["max_rms"] > RMS_LIMIT
    matched = _row(table, 6)
    assert matched["max_rms"] < RMS_LIMIT < matched["f1"]
    for i, (_, feasible, why) in enumerate(FEASIBILITY):
        assert bool(table.at[i, "feasible"]) is feasible, why


def test_without_the_front_only_three_designs_run(reference):
    section = CFG.verify.model_copy(update={"verify_front": False})
    table, conditions = verify(_pareto(reference), OPTIMUM, section, CTX)
    assert list(table["role"]) == ["optimum", "baseline", "paper_optimum"]
    _one_row_per_orbit(conditions)


# -- the worst reading (MODEL.md section 7) of the same designs, and both readings from one run.
# At 2 Hz the soft designs (the optimum OPT, SOFT, the paper's optimum) reach, from most starts but not from
# rest, an orbit riding the rebound stop (OPT: RMS 8.7 m/s^2 against 0.76 from rest); at 3 Hz, and the
# baseline at both, there is one orbit.
WORST_CFG = parse_config({"study": STUDY, "verify": {"verify_front": False}})


@pytest.fixture(scope="module")
def worst(reference):
    return verify(_pareto(reference), OPTIMUM, WORST_CFG.verify, problem_of(WORST_CFG))


def test_worst_reading_reads_every_orbit(worst):
    table, conditions = worst
    _one_row_per_orbit(conditions)
    for role in ("optimum", "baseline", "paper_optimum"):
        row = table[table["role"] == role].iloc[0]
        c = conditions[conditions["role"] == role]
        assert row["f2"] == c["max_side_force"].max()  # every orbit
        rms = c.loc[c["orbit_id"] == 0, "rms_acceleration"].to_numpy()  # the worst orbit per condition
        assert row["f1"] == pytest.approx(_f1_of_two(rms), rel=1e-12)
        assert row["max_rms"] == rms.max()
    opt, base = table.iloc[0], table.iloc[1]
    hidden = conditions[(conditions["role"] == "optimum") & (conditions["frequency_Hz"] == 2.0)]
    assert len(hidden) == 2 and hidden["stop_penetration"].iloc[0] > 0 and not hidden["from_rest"].iloc[0]
    assert opt["max_rms"] > RMS_LIMIT and not opt["feasible"]  # its hidden stop orbit breaks the RMS limit
    assert bool(opt["worst_differs"]) and not bool(base["worst_differs"])


def test_both_readings_come_from_one_run(verified, worst):
    rest, worst_table = verified[0].iloc[:3], worst[0]
    for r in ("f1", "f2"):
        assert (rest[r] == rest[f"{r}_from_rest"]).all() and (worst_table[r] == worst_table[f"{r}_worst"]).all()
        for col in (f"{r}_from_rest", f"{r}_worst"):  # the same in either study reading
            np.testing.assert_array_equal(rest[col].to_numpy(), worst_table[col].to_numpy())
    # one orbit per condition: the readings agree; a hidden orbit: the worst reading is larger
    base = worst_table.iloc[1]
    assert base["f1_worst"] == base["f1_from_rest"] and base["f2_worst"] == base["f2_from_rest"]
    opt = worst_table.iloc[0]
    assert opt["f1_worst"] > 5 * opt["f1_from_rest"] and opt["f2_worst"] > opt["f2_from_rest"]
    # the from-rest reading of the worst run is the orbit each condition's start from rest reached
    c = worst[1]
    c = c[(c["role"] == "optimum") & c["from_rest"]]
    assert opt["f2_from_rest"] == c["max_side_force"].max()
    # the paper's optimum at 2 Hz: its worst steady state is the non-periodic entry, the start from rest's a calm
    # orbit (MODEL.md 6.1), so only the worst reading's f1 rests on a chaotic window's RMS
    paper_rest, paper_worst = rest.iloc[2], worst_table.iloc[2]
    assert paper_worst["role"] == "paper_optimum" and bool(paper_worst["f1_nonperiodic"])
    assert not bool(paper_rest["f1_nonperiodic"]) and paper_rest["f1_rms_spread_max"] == 0.0
    chaos = worst[1][(worst[1]["role"] == "paper_optimum") & (worst[1]["orbit_periods"] == 0)]
    assert len(chaos) == 1 and paper_worst["f1_rms_spread_max"] == chaos["rms_spread"].iloc[0] > 0
