"""Impossible inputs where they enter: the command line, the YAML config, the model's own guards.

Each bad value gives one line naming the setting, the value and what is allowed, and exit code 2.
"""
from pathlib import Path

import numpy as np
import pytest

from pipeline.cli import main
from pipeline.config import ConfigError, load_config
from pipeline.model import gas
from pipeline.model.parameters import TEMPERATURE_RANGE_C, sun2025

BASE = "L1=0.4,L3=0.23,Dz=0.003,Dd=0.005,n=3"
SMOKE = Path(__file__).resolve().parents[2] / "configs" / "smoke.yaml"


def _one_line(capsys, *args, code=2):
    assert main(list(args)) == code
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert out == "" and len(lines) == 1, err
    return lines[0]


@pytest.mark.parametrize("T", ["-200", "-250", "1e6", "301"])
def test_temperature_outside_the_gas_laws_range_is_refused_with_the_range(capsys, T):
    line = _one_line(capsys, "evaluate", "--design", BASE, "--temperature", T, "--frequency", "1")
    assert "--temperature" in line and T in line and "-50 to 300 degC" in line


def test_config_temperature_outside_the_range_is_refused(tmp_path, capsys):
    f = tmp_path / "cold.yaml"
    f.write_text("run: {name: cold}\nstudy:\n  temperatures_C: [-200]\n")
    line = _one_line(capsys, "sample", "--config", str(f))
    assert "study.temperatures_C" in line and "-200" in line and "-50 to 300 degC" in line
    line = _one_line(capsys, "sample", "--config", str(SMOKE), "--set", "trajectories.temperatures_C=[1e6]")
    assert "trajectories.temperatures_C" in line and "1000000" in line


def test_the_range_is_where_the_law_still_has_its_root():
    """Inside the range the Beattie-Bridgeman root exists and agrees with the reference law at the charge;
    at -200 degC (inside absolute zero's bound, outside ours) the root finder cannot bracket it."""
    P = sun2025()
    for T_C in TEMPERATURE_RANGE_C:
        v = gas.molar_volume(P.P_ni, T_C + 273.15, "bb", P)
        assert v == pytest.approx(gas.molar_volume(P.P_ni, T_C + 273.15, "reference", P), rel=0.01)
    with pytest.raises(ValueError, match="different signs"):
        gas.molar_volume(P.P_ni, -200 + 273.15, "bb", P)
    with pytest.raises(ValueError, match="-50 to 300 degC"):
        gas.gas_charge("bb", "recharged", -200.0, P)


def test_orifices_wider_than_the_piston_are_a_failed_result_not_ok(capsys):
    """Three 1 m orifices in a 90 mm piston: a result with status failed and a message (exit 0)."""
    import json

    assert main(["evaluate", "--design", "L1=0.4,L3=0.23,Dz=1,Dd=0.005,n=3", "--temperature", "20",
                 "--frequency", "1", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    c = doc["conditions"][0]
    assert c["status"] == "failed" and "do not fit the piston" in c["message"] and "A_o" in c["message"]
    assert not doc["feasible"]


def test_orifice_fit_is_the_piston_area():
    from pipeline.model.ride.cases import build_cases

    P = sun2025()
    dz_edge = np.sqrt((P.A_o / (0.25 * np.pi) - 0.005 ** 2) / 3)  # n pi Dz^2/4 + pi Dd^2/4 = A_o
    cases = build_cases(0.4, 0.23, [0.003, 0.99 * dz_edge, 1.01 * dz_edge, np.inf], 0.005, 3, 20.0, 1.0, 0.05, P)
    assert list(cases.status) == ["ok", "ok", "failed", "failed"]
    assert "non-finite" in cases.message[3]


def test_repeated_design_key_is_refused(capsys):
    line = _one_line(capsys, "evaluate", "--design", "L1=0.4,L1=0.5,L3=0.23,Dz=0.003,Dd=0.005,n=3")
    assert "--design" in line and "L1 is given twice" in line and "0.5" in line


def test_repeated_yaml_key_is_refused_with_its_line(tmp_path):
    f = tmp_path / "twice.yaml"
    f.write_text("run: {name: twice}\nsample:\n  seed: 7\nsimulate:\n  n_jobs: 1\nsample:\n  n_samples: 40\n")
    with pytest.raises(ConfigError, match=r"twice.yaml is not valid YAML: line 6, column 1: key 'sample' is repeated \(first at line 2\)"):
        load_config(f)
    f.write_text("run: {name: twice}\nsample:\n  seed: 7\n  seed: 8\n")
    with pytest.raises(ConfigError, match="line 4, column 3: key 'seed' is repeated"):
        load_config(f)


def test_tab_in_yaml_names_line_column_and_the_tab(tmp_path, capsys):
    f = tmp_path / "tab.yaml"
    f.write_text("run:\n  name: tab\nsample:\n\tseed: 7\n")
    line = _one_line(capsys, "sample", "--config", str(f))
    assert "tab.yaml" in line and "line 4, column 1" in line and "tab" in line and "spaces" in line


def test_yaml_syntax_error_names_line_and_column(tmp_path):
    f = tmp_path / "open.yaml"
    f.write_text("run: {name: open\nsample:\n  seed: 7\n")
    with pytest.raises(ConfigError, match=r"open.yaml is not valid YAML: line \d+, column \d+: "):
        load_config(f)


def test_n_jobs_above_the_cores_is_capped_with_a_note(capsys, tmp_path):
    from pipeline.config import available_cores

    cores = available_cores()
    cfg = load_config(SMOKE, [f"run.data_dir={tmp_path}", "simulate.n_jobs=1000", "fit.n_jobs=1"])
    assert cfg.simulate.n_jobs == cores and cfg.fit.n_jobs == 1
    assert len(cfg.notes) == 1 and "simulate.n_jobs=1000" in cfg.notes[0] and f"{cores} cores" in cfg.notes[0]
    assert main(["sample", "--config", str(SMOKE), "--set", f"run.data_dir={tmp_path}",
                 "--set", "simulate.n_jobs=1000"]) == 0
    assert "note: simulate.n_jobs=1000 capped" in capsys.readouterr().err
    assert not load_config(SMOKE).notes or cores < 2  # the shipped configs ask for no more than 2
