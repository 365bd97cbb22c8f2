"""The command line contract: JSON documents and one-line errors with exit code 2."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pipeline.cli import main
from pipeline.model import PAPER_OPTIMUM_DESIGN

BASE = "L1=0.4,L3=0.23,Dz=0.003,Dd=0.005,n=3"
SMOKE = str(Path(__file__).resolve().parents[2] / "configs" / "smoke.yaml")


def run_cli(capsys, *args):
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_evaluate_one_condition_json_contract(capsys):
    code, out, err = run_cli(capsys, "evaluate", "--design", BASE, "--temperature", "20", "--frequency", "3", "--json")
    assert code == 0
    doc = json.loads(out)  # one JSON document, nothing else on stdout
    assert set(doc) >= {"design", "L2", "conditions", "f1", "f2", "feasible"}
    assert doc["design"] == {"L1": 0.4, "L3": 0.23, "Dz": 0.003, "Dd": 0.005, "n": 3}
    assert doc["L2"] == pytest.approx(0.12991, abs=1e-5)
    assert len(doc["conditions"]) == 1 and doc["f1"] is None and doc["f2"] is None
    c = doc["conditions"][0]
    for key in ("temperature_C", "frequency_Hz", "amplitude_m", "status", "message", "rms_acceleration",
                "peak_acceleration", "max_side_force", "travel_min", "travel_max", "stop_penetration"):
        assert key in c
    assert c["status"] == "ok" and c["amplitude_m"] == 0.05
    assert c["rms_acceleration"] == pytest.approx(2.30, abs=0.01)  # MODEL.md: baseline 1.0-2.3 at 0.05 m


def test_evaluate_nine_conditions_fills_objectives(capsys):
    code, out, _ = run_cli(capsys, "evaluate", "--design", BASE, "--json")
    doc = json.loads(out)
    assert code == 0 and len(doc["conditions"]) == 9
    rms = np.array([c["rms_acceleration"] for c in doc["conditions"]])
    assert doc["f1"] == pytest.approx(rms.mean() + 3 * rms.std(), rel=1e-12)
    assert doc["f2"] == pytest.approx(max(c["max_side_force"] for c in doc["conditions"]))
    assert doc["feasible"] is False  # baseline L2 = 0.12991 < 0.13
    # ... and says so: the L2 limit is its only violation (every RMS is 1.0-2.3 m/s^2, far under 25)
    assert doc["violations"] == [{"constraint": "L2_min", "value": doc["L2"], "limit": 0.13,
                                  "message": "L2 = 0.12991 m < 0.13 m"}]


def test_evaluate_amplitude_and_eos_options(capsys):
    _, out, _ = run_cli(capsys, "evaluate", "--design", BASE, "--temperature", "20", "--frequency", "3",
                        "--amplitude", "0.2", "--eos", "reference", "--json")
    doc = json.loads(out)
    assert doc["eos"] == "reference" and doc["conditions"][0]["amplitude_m"] == 0.2
    assert doc["conditions"][0]["stop_penetration"] > 0.01  # passes full jounce at 0.2 m (damped stops: 17 mm)


def test_evaluate_readable_table(capsys):
    code, out, _ = run_cli(capsys, "evaluate", "--design", BASE, "--temperature", "20", "--frequency", "3")
    assert code == 0 and "RMS" in out and "L2 = 0.12991" in out


def test_unrepresentable_design_is_a_failed_result_exit_0(capsys):
    code, out, _ = run_cli(capsys, "evaluate", "--design", "L1=0.15,L3=0.23,Dz=0.003,Dd=0.005,n=3",
                           "--temperature", "20", "--frequency", "1", "--json")
    doc = json.loads(out)
    assert code == 0
    assert doc["conditions"][0]["status"] == "failed" and doc["conditions"][0]["message"]
    assert doc["conditions"][0]["rms_acceleration"] is None and doc["feasible"] is False


def test_curves_json(capsys):
    code, out, _ = run_cli(capsys, "curves", "--design", BASE, "--temperature", "20", "--points", "-0.12,0,0.1",
                           "--json")
    doc = json.loads(out)
    assert code == 0 and doc["w"] == [-0.12, 0.0, 0.1]
    assert set(doc["gas_pressure"]) == {"bb", "ideal_isothermal", "ideal_adiabatic", "reference"}
    assert doc["gas_pressure"]["bb"][1] == pytest.approx(145e5)
    assert doc["wheel_force"][1] == pytest.approx(2.94e4)  # static equilibrium
    assert doc["side_force"][1] == pytest.approx(0.0, abs=1e-6)
    for key in ("piston_travel", "rod_angle", "motion_ratio"):
        assert len(doc[key]) == 3


def test_curves_default_grid_and_equals_form(capsys):
    _, out, _ = run_cli(capsys, "curves", "--design", BASE, "--temperature", "120", "--json")
    doc = json.loads(out)
    assert len(doc["w"]) == 200 and doc["w"][0] == pytest.approx(-0.12) and doc["w"][-1] == pytest.approx(0.363)
    _, out2, _ = run_cli(capsys, "curves", "--design", BASE, "--temperature", "20", "--points=-0.1,0.2", "--json")
    assert json.loads(out2)["w"] == [-0.1, 0.2]


def test_damper_json(capsys):
    code, out, _ = run_cli(capsys, "damper", "--design", BASE, "--velocity", "-1,-0.3,0.3,1", "--json")
    doc = json.loads(out)
    f = np.array(doc["force"])
    assert code == 0 and doc["velocity"] == [-1, -0.3, 0.3, 1]
    assert np.all(np.sign(f) == np.sign(doc["velocity"]))
    assert abs(f[0]) > abs(f[3])  # rebound is the stiffer stroke


@pytest.mark.parametrize("args, words", [
    (["evaluate", "--design", "L1=0.4,L3=0.23,Dz=0.003,Dd=0.005,n=3,Q=1"], ["--design", "'Q'", "L1, L3"]),
    (["evaluate", "--design", "L1=0.4,L3=0.23,Dz=0.003,Dd=0.005"], ["--design", "missing n"]),
    (["evaluate", "--design", "L1=abc,L3=0.23,Dz=0.003,Dd=0.005,n=3"], ["L1", "'abc'", "not a number"]),
    (["evaluate", "--design", "L1=0.4,L3=0.23,Dz=-0.003,Dd=0.005,n=3"], ["Dz", "-0.003", "> 0"]),
    (["evaluate", "--design", "L1=0.4,L3=0.23,Dz=0.003,Dd=0.005,n=2.5"], ["n", "2.5", "positive integer"]),
    (["evaluate", "--design", "L1=0.4,L3=0.23,Dz=0.003,Dd=0.005,n=0"], ["n", "positive integer"]),
    (["evaluate", "--design", BASE, "--eos", "vdw"], ["--eos", "'vdw'", "bb, ideal_isothermal"]),
    (["evaluate", "--design", BASE, "--charge", "hot"], ["--charge", "'hot'", "recharged, relevelled, sealed"]),
    (["evaluate", "--design", BASE, "--frequency", "-3"], ["--frequency", "-3", "> 0"]),
    (["evaluate", "--design", BASE, "--temperature", "abc"], ["--temperature", "'abc'"]),
    (["damper", "--design", BASE, "--velocity", "x"], ["--velocity", "'x'"]),
    (["evaluate"], ["--design"]),
    (["evaluate", "--design", BASE, "--orbit", "best"], ["--orbit", "'best'", "worst, from_rest"]),
    (["sample", "--config", SMOKE, "--set", "study.orbit=best"], ["study.orbit='best'", "worst"]),
    (["sample", "--config", SMOKE, "--set", "model.ride.start_travel=[-1,0,1.5]"],
     ["model.ride.start_travel", "1.5", "[-1, 1]"]),
    (["sample", "--config", SMOKE, "--set", "model.ride.start_velocity=[-0.5,0.5]"],
     ["model.ride.start_velocity", "0 among them"]),
    (["sample", "--config", SMOKE, "--set", "model.parameters.c_stop=-1"], ["c_stop", ">= 0"]),
    (["fit", "--config", "does/not/exist.yaml"], ["does/not/exist.yaml", "not found"]),
])
def test_bad_input_one_line_exit_2(capsys, args, words):
    code, out, err = run_cli(capsys, *args)
    assert code == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    for w in words:
        assert w in lines[0]


def test_console_script_exit_code_and_no_traceback():
    p = subprocess.run([sys.executable, "-m", "pipeline.cli", "evaluate", "--design", "L1=0.4"],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "Traceback" not in p.stderr and p.stdout == ""


@pytest.mark.parametrize("command", [["evaluate", "--design", BASE], ["sample"], ["run"]])
def test_empty_config_file_exit_2_names_the_file(capsys, tmp_path, command):
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    code, out, err = run_cli(capsys, *command, "--config", str(empty))
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and str(empty) in lines[0] and "empty" in lines[0]
    assert not (tmp_path / "data").exists()


def test_evaluate_readable_nine_conditions_prints_each_objective(capsys):
    from pipeline.model.study import OBJECTIVES

    code, out, _ = run_cli(capsys, "evaluate", "--design", BASE)
    last = out.strip().splitlines()[-1]
    assert code == 0 and "feasible: False (L2 = 0.12991 m < 0.13 m)" in last  # the reason, not just the verdict
    for o in OBJECTIVES:
        assert f"{o.label} = " in last and o.unit in last


def test_violations_name_each_failed_constraint(capsys, tmp_path):
    # A lowered RMS limit (2 m/s^2) puts the baseline's 3 Hz conditions (RMS 2.30) over it, the 1-2 Hz
    # ones (1.04, 1.30) under it; a lowered L2 window (0.10-0.12 m) puts L2 = 0.12991 m above it.
    config = _config_file(tmp_path, {"study": {"rms_limit_m_s2": 2.0, "L2_min_m": 0.10, "L2_max_m": 0.12,
                                             "temperatures_C": [20], "frequencies_Hz": [1, 3]}})
    code, out, _ = run_cli(capsys, "evaluate", "--design", BASE, "--config", config, "--json")
    doc = json.loads(out)
    assert code == 0 and doc["feasible"] is False
    kinds = [v["constraint"] for v in doc["violations"]]
    assert kinds == ["L2_max", "rms_limit"]
    l2, rms = doc["violations"]
    assert l2["limit"] == 0.12 and l2["message"] == "L2 = 0.12991 m > 0.12 m"
    three = doc["conditions"][1]
    assert (rms["temperature_C"], rms["frequency_Hz"], rms["orbit"]) == (20, 3, 0)
    assert rms["value"] == three["orbits"][0]["rms_acceleration"] and rms["limit"] == 2.0
    assert rms["message"].startswith("RMS = 2.3") and "> 2 m/s^2 at 20 degC, 3 Hz, 0.05 m" in rms["message"]


def test_violations_of_a_failed_condition(capsys):
    code, out, _ = run_cli(capsys, "evaluate", "--design", "L1=0.15,L3=0.23,Dz=0.003,Dd=0.005,n=3",
                           "--temperature", "20", "--frequency", "1", "--json")
    doc = json.loads(out)
    (v,) = doc["violations"]
    assert v["constraint"] == "condition_failed" and "20 degC, 1 Hz" in v["message"]
    assert doc["conditions"][0]["orbits"] == [] and doc["conditions"][0]["n_orbits"] == 0


def _config_file(tmp_path, raw):
    import yaml

    path = tmp_path / "cli.yaml"
    path.write_text(yaml.safe_dump({"run": {"name": "cli"}, **raw}))
    return str(path)


# -- every steady state (MODEL.md sections 6.1, 7): the contract an independent implementation is checked by

CONDITION_KEYS = {"temperature_C", "frequency_Hz", "amplitude_m", "status", "message", "rms_acceleration",
                  "peak_acceleration", "max_side_force", "travel_min", "travel_max", "stop_penetration",
                  "stop_force_peak", "orbit_periods", "settle_time", "rms_spread", "n_windows", "orbits",
                  "n_orbits", "n_starts", "n_failed_starts"}
ORBIT_KEYS = {"rms_acceleration", "peak_acceleration", "max_side_force", "travel_min", "travel_max",
              "stop_penetration", "stop_force_peak", "orbit_periods", "basin_share", "from_rest", "rms_spread",
              "n_windows"}
# The optimum of the study's first full run (MODEL.md 6.1): at 20 degC, 1 Hz, 0.05 m a calm orbit from rest
# (RMS 1.13) and, from the bump start and most others, an orbit riding the rebound stop (RMS 7.73, 11 mm).
FIRST_OPTIMUM = "L1=0.594,L3=0.360,Dz=0.00323,Dd=0.00866,n=4"
PAPER_OPTIMUM = ",".join(f"{k}={v}" for k, v in PAPER_OPTIMUM_DESIGN.items())
# A soft short-armed design at 0.2 m, 2 Hz, 20 degC: 8 of the 15 starts (the start from rest among them) take
# the arm to the vertical, the other 7 reach one orbit riding both stops.
BREAKS = ("L1=0.3561,L3=0.3078,Dz=0.0057,Dd=0.0106,n=5", "--temperature", "20", "--frequency", "2",
          "--amplitude", "0.2")
ENVELOPE = {"rms_acceleration": max, "peak_acceleration": max, "max_side_force": max, "stop_penetration": max,
            "stop_force_peak": max, "travel_min": min, "travel_max": max}


def _evaluate(capsys, design, *args):
    code, out, _ = run_cli(capsys, "evaluate", "--design", design, *args, "--json")
    assert code == 0
    return json.loads(out)


@pytest.mark.parametrize("orbit, n_starts", [("worst", 15), ("from_rest", 1)])
def test_evaluate_json_keys_in_both_readings(capsys, orbit, n_starts):
    doc = _evaluate(capsys, BASE, "--temperature", "20", "--frequency", "1", "--orbit", orbit)
    assert doc["orbit"] == orbit and isinstance(doc["violations"], list)
    (c,) = doc["conditions"]
    assert set(c) == CONDITION_KEYS
    assert c["n_starts"] == n_starts and c["n_failed_starts"] == 0 and c["n_orbits"] == len(c["orbits"]) == 1
    (o,) = c["orbits"]  # the baseline has one steady state here (MODEL.md section 7)
    assert set(o) == ORBIT_KEYS and o["from_rest"] is True and o["basin_share"] == 1.0
    assert o["rms_acceleration"] == c["rms_acceleration"] == pytest.approx(1.04, abs=0.01)
    assert o["rms_spread"] == c["rms_spread"] == 0.0 and o["n_windows"] == c["n_windows"] == 1  # a periodic orbit


def test_the_config_gives_the_default_reading(capsys, tmp_path):
    config = _config_file(tmp_path, {"study": {"orbit": "from_rest"}})
    doc = _evaluate(capsys, BASE, "--temperature", "20", "--frequency", "1", "--config", config)
    assert doc["orbit"] == "from_rest" and doc["conditions"][0]["n_starts"] == 1
    assert _evaluate(capsys, BASE, "--temperature", "20", "--frequency", "1")["orbit"] == "worst"


def test_a_design_with_two_orbits_lists_both(capsys):
    worst = _evaluate(capsys, FIRST_OPTIMUM, "--temperature", "20", "--frequency", "1")
    (c,) = worst["conditions"]
    assert c["n_orbits"] == 2 and c["n_starts"] == 15 and c["n_failed_starts"] == 0
    stop, calm = c["orbits"]  # largest RMS first
    assert stop["rms_acceleration"] == pytest.approx(7.73, rel=0.01)
    assert stop["travel_min"] < -0.12 and stop["stop_penetration"] == pytest.approx(0.011, abs=1e-3)  # rebound
    assert calm["rms_acceleration"] == pytest.approx(1.13, abs=0.01) and calm["stop_penetration"] == 0.0
    assert (stop["from_rest"], calm["from_rest"]) == (False, True)
    assert stop["basin_share"] + calm["basin_share"] == pytest.approx(1.0)
    assert stop["basin_share"] > 0.5  # most starts (MODEL.md: 11 of 15) ride the stop
    for key, combine in ENVELOPE.items():  # the condition's figures are the envelope over its orbits
        assert c[key] == combine(stop[key], calm[key]), key
    assert c["orbit_periods"] == stop["orbit_periods"] == 1
    # the paper's reading: one start, the calm orbit, the same figures as the worst run's orbit from rest
    rest = _evaluate(capsys, FIRST_OPTIMUM, "--temperature", "20", "--frequency", "1", "--orbit", "from_rest")
    (r,) = rest["conditions"]
    assert r["n_starts"] == 1 and len(r["orbits"]) == 1 and r["orbits"][0]["from_rest"] is True
    for key in ENVELOPE:
        assert r[key] == pytest.approx(calm[key], rel=1e-3, abs=1e-6), key


def test_a_chaotic_condition_carries_its_spread(capsys):
    """The paper's optimum at 2 Hz (MODEL.md 6.1): 9 of the 15 starts in a non-periodic motion on the rebound
    stop, read from 9 windows whose RMS spread by a few per cent; the start from rest on a calm orbit."""
    worst = _evaluate(capsys, PAPER_OPTIMUM, "--temperature", "20", "--frequency", "2")
    (c,) = worst["conditions"]
    chaos, calm = c["orbits"]
    assert chaos["orbit_periods"] == 0 and chaos["n_windows"] == 9 and chaos["basin_share"] == pytest.approx(9 / 15)
    assert 0.0 < chaos["rms_spread"] < 0.05 * chaos["rms_acceleration"]
    assert (calm["rms_spread"], calm["n_windows"]) == (0.0, 1)
    assert (c["rms_spread"], c["n_windows"]) == (chaos["rms_spread"], 9)  # the condition is read on the worst
    rest = _evaluate(capsys, PAPER_OPTIMUM, "--temperature", "20", "--frequency", "2", "--orbit", "from_rest")
    (r,) = rest["conditions"]
    assert (r["rms_spread"], r["n_windows"]) == (0.0, 1) and r["orbits"][0]["orbit_periods"] == 1
    code, out, _ = run_cli(capsys, "evaluate", "--design", PAPER_OPTIMUM, "--temperature", "20", "--frequency", "2")
    row = next(line for line in out.splitlines() if line.split()[:2] == ["20", "2"])
    assert code == 0 and f"non-periodic (sd {chaos['rms_spread']:.2g} over 9 windows) / 0.71 from rest" in row


def test_the_table_names_the_orbits(capsys):
    code, out, _ = run_cli(capsys, "evaluate", "--design", FIRST_OPTIMUM, "--temperature", "20", "--frequency", "1")
    row = next(line for line in out.splitlines() if line.split()[:2] == ["20", "1"])
    assert code == 0 and "2 orbits: 7.7" in row and " / 1.13 from rest" in row


def test_a_failed_start_is_a_violation_in_the_worst_reading_only(capsys):
    worst = _evaluate(capsys, *BREAKS)
    (c,) = worst["conditions"]
    assert c["status"] == "ok" and c["n_failed_starts"] == 8 and c["n_starts"] == 15
    assert sum(o["basin_share"] for o in c["orbits"]) == pytest.approx(7 / 15)
    assert not any(o["from_rest"] for o in c["orbits"])  # the start from rest is one of the failed ones
    kinds = {v["constraint"]: v for v in worst["violations"]}
    assert kinds["failed_start"]["value"] == 8 and "arm_vertical" in kinds["failed_start"]["message"]
    assert set(kinds) == {"L2_min", "rms_limit", "failed_start"}  # L2 0.117 m; RMS 77 m/s^2 on both stops
    rest = _evaluate(capsys, *BREAKS, "--orbit", "from_rest")
    (r,) = rest["conditions"]
    assert r["status"] == "failed" and r["orbits"] == [] and r["n_failed_starts"] == 1
    assert r["rms_spread"] is None and r["n_windows"] == 0  # no window read
    assert [v["constraint"] for v in rest["violations"]] == ["L2_min", "condition_failed"]
    assert rest["feasible"] is worst["feasible"] is False
