"""The terrain study (MODEL.md section 9): pooling over roads, objectives, the ride-limiting speed, the CLI.

Independent values: pooling rules and the ride-limit interpolation on hand
numbers; f1 and f2 recomputed from the per-condition figures by MODEL.md's
definitions; the CLI's bad inputs (one line, exit 2).
"""
import json

import numpy as np
import pytest

from pipeline.cli import main
from pipeline.model import BASELINE_DESIGN, sun2025
from pipeline.model.terrain import (RoadRuns, TerrainSettings, TerrainStudySettings, evaluate_terrain, limit_speed,
                                    pool_roads)
from pipeline.model.terrain.runs import FIGURE_NAMES

DESIGN = "L1=0.4,L3=0.23,Dz=0.003,Dd=0.005,n=3"


def _runs(aw, status=None, **figs):
    n = len(aw)
    status = np.array(status or ["ok"] * n, dtype=object)
    cols = {name: np.asarray(figs.get(name, np.ones(n)), dtype=float) for name in FIGURE_NAMES}
    cols["weighted_rms_acceleration"] = np.asarray(aw, dtype=float)
    return RoadRuns(status=status, status_code=np.where(status == "ok", 0, 1), message=np.where(
        status == "ok", "", "the arm went vertical").astype(object), **cols)


def test_pooling_rules_on_hand_numbers():
    r = _runs([1.0, 2.0, 2.0, 3.0, 4.0, 5.0], rms_acceleration=[1, 1, 7, 1, 1, 1], vdv=[1, 2, 3, 1, 1, 1],
              travel_min=[-1, -3, -2, 0, 0, 0], travel_max=[1, 3, 2, 0, 0, 0], max_side_force=[5, 9, 7, 1, 2, 3],
              stop_time_share=[0, 0.3, 0, 0, 0, 0])
    p = pool_roads(r, seeds=(1, 2, 3))
    assert p.weighted_rms_acceleration[0] == pytest.approx(np.sqrt((1 + 4 + 4) / 3))  # root mean square: sqrt 3
    assert p.rms_acceleration[0] == pytest.approx(np.sqrt(51 / 3))
    assert p.vdv[0] == pytest.approx((1 + 16 + 81) ** 0.25)
    assert (p.travel_min[0], p.travel_max[0], p.max_side_force[0]) == (-3, 3, 9)
    assert p.stop_time_share[0] == pytest.approx(0.1)
    assert p.weighted_rms_stderr[0] == pytest.approx(np.std([1, 2, 2], ddof=1) / np.sqrt(3))
    assert p.weighted_rms_stderr[1] == pytest.approx(1 / np.sqrt(3))


def test_a_failed_road_fails_its_condition_with_its_seed():
    p = pool_roads(_runs([1.0, np.nan, 1.0, 1.0], status=["ok", "failed", "ok", "ok"]), seeds=(4, 9))
    assert list(p.status) == ["failed", "ok"]
    assert p.message[0] == "road seed 9: the arm went vertical"
    assert np.isnan(p.weighted_rms_acceleration[0]) and p.weighted_rms_acceleration[1] == 1.0


@pytest.mark.parametrize("aw, expected, note", [
    ([0.5, 0.8, 1.2, 1.5], 4.0 + 2.0 * (1.0 - 0.8) / (1.2 - 0.8), ""),
    ([0.5, 1.0, 0.9, 1.5], 6.0 + 2.0 * 0.1 / 0.6, ""),  # at the limit counts as under it
    ([1.1, 0.8, 0.9, 0.9], None, "first speed"),
    ([0.5, 0.6, 0.7, 0.8], None, "every speed"),
    ([0.5, 0.6, np.nan, 0.8], 4.0, "failed"),
])
def test_ride_limit_interpolation_on_hand_numbers(aw, expected, note):
    v, msg = limit_speed([2.0, 4.0, 6.0, 8.0], aw, 1.0)
    assert v == (pytest.approx(expected) if expected is not None else None)
    assert note in msg


def test_objectives_from_the_conditions_figures():
    """f1 = mu + 3 sigma (population) of a_w over the conditions, f2 the largest side force of any road."""
    s = TerrainStudySettings(speeds=(5.0, 10.0), temperatures_C=(20.0, 120.0), seeds=(1, 2))
    r = evaluate_terrain([BASELINE_DESIGN], s, sun2025(), terrain=TerrainSettings(t_settle=2.0, t_window=4.0))
    aw = r.weighted_rms[0]
    assert len(aw) == 4 and (r.figures.status == "ok").all()
    assert r.f1[0] == pytest.approx(aw.mean() + 3 * aw.std())
    assert r.f2[0] == pytest.approx(np.nanmax(r.runs.max_side_force))
    assert not r.feasible[0]  # the baseline's L2 = 0.1299 m is under 0.13 m
    assert r.L2[0] < 0.13


@pytest.mark.parametrize("args, needle", [
    (["--road", "Z", "--speed", "10"], "--road: 'Z' is not an ISO 8608 class"),
    (["--road", "D", "--speed", "0"], "--speed: '0': must be > 0"),
    (["--road", "D", "--speed", "-5"], "--speed: '-5': must be > 0"),
    (["--road", "D", "--seeds", ","], "--seeds: no value given"),
    (["--road", "D", "--seeds", "1.5"], "road seeds are integers >= 0"),
    (["--road", "D", "--speed", "10", "--temperature", "-200"], "--temperature: '-200': outside the model's range"),
])
def test_cli_bad_terrain_input_is_one_line_and_exit_2(args, needle, capsys):
    assert main(["evaluate", "--design", DESIGN, *args]) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and "\n" not in err


def test_cli_ride_limit_bad_input(capsys):
    assert main(["ride-limit", "--design", DESIGN, "--road", "J"]) == 2
    assert main(["ride-limit", "--design", DESIGN, "--speeds", "4,2"]) == 2
    assert main(["ride-limit", "--design", DESIGN, "--limit", "0"]) == 2
    assert main(["ride-limit", "--design", DESIGN, "--temperature", "400"]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 4


def test_cli_evaluate_on_a_road_and_from_a_terrain_config(tmp_path, capsys):
    assert main(["evaluate", "--design", DESIGN, "--road", "c", "--speed", "5", "--seeds", "1", "--temperature", "20",
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    c = doc["conditions"][0]
    assert (c["road_class"], c["speed_m_s"], c["temperature_C"]) == ("C", 5.0, 20.0)
    for key in ("rms_acceleration", "weighted_rms_acceleration", "weighted_rms_stderr", "vdv", "peak_acceleration",
                "max_side_force", "travel_min", "travel_max", "stop_penetration", "stop_time_share", "status", "message"):
        assert key in c
    assert c["weighted_rms_acceleration"] == pytest.approx(0.111, rel=0.01)  # MODEL.md 9's reference, seed 1
    assert doc["f1"] is None
    cfg = tmp_path / "t.yaml"
    cfg.write_text("run: {name: t}\nterrain: {speeds_m_s: [5], temperatures_C: [20, 70], seeds: [1], t_window_s: 4}\n")
    assert main(["evaluate", "--design", DESIGN, "--config", str(cfg), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert len(doc["conditions"]) == 2 and doc["f1"] is not None and doc["f2"] is not None
    assert main(["ride-limit", "--design", DESIGN, "--config", str(cfg), "--speeds", "2,4", "--road", "A",
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["speed_limit_m_s"] is None and "every speed" in doc["note"] and len(doc["weighted_rms"]) == 2
