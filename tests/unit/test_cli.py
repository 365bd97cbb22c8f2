"""The command line contract: JSON documents and one-line errors with exit code 2."""
import json
import subprocess
import sys

import numpy as np
import pytest

from pipeline.cli import main

BASE = "L1=0.4,L3=0.23,Dz=0.003,Dd=0.005,n=3"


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


def test_evaluate_amplitude_and_eos_options(capsys):
    _, out, _ = run_cli(capsys, "evaluate", "--design", BASE, "--temperature", "20", "--frequency", "3",
                        "--amplitude", "0.2", "--eos", "reference", "--json")
    doc = json.loads(out)
    assert doc["eos"] == "reference" and doc["conditions"][0]["amplitude_m"] == 0.2
    assert doc["conditions"][0]["stop_penetration"] > 0.02  # passes full jounce at 0.2 m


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
    assert code == 0 and "feasible: False" in last
    for o in OBJECTIVES:
        assert f"{o.label} = " in last and o.unit in last
