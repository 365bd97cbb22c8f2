"""isu replicates on the smoke study: its table holds each seed's recommendation, verified values and
hypervolume as the run's artifacts give them (recomputed here by hand), a rerun is resumable, and bad
seed lists are refused in one line."""
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.config import ConfigError, parse_config
from pipeline.replicates import replicates

SMOKE_CONFIG = Path(__file__).resolve().parents[2] / "configs" / "smoke.yaml"


def test_replicates_table_from_the_run_folders(smoke_run, hand_hypervolume):
    cfg, folder = smoke_run
    sets = [f"run.data_dir={cfg.run.data_dir}", f"replicates.seeds=[{cfg.sample.seed}]"]
    table = replicates(SMOKE_CONFIG, sets, log=lambda s: None)
    assert list(table["seed"]) == [cfg.sample.seed] and table["run"].iloc[0] == folder.path.name  # the run itself
    row = table.iloc[0]
    ver = pd.read_csv(folder.path / "verification.csv")
    opt = json.loads((folder.path / "optimum.json").read_text())
    rec = ver[ver["role"] == "optimum"].iloc[0]
    assert (row["f1"], row["f2"]) == (rec["f1"], rec["f2"]) and row["refine_status"] == opt["refine"]["status"]
    assert row["f1_stated"] == pytest.approx(row["f1"], rel=1e-12)  # what optimum.json states is what verify reran
    # the verified front of every design the run simulated, by hand
    parts = [pd.read_parquet(folder.path / "responses.parquet"), pd.read_parquet(folder.path / "infill.parquet"),
             ver[ver["role"].isin(["optimum", "proposal", "pareto"])]]
    every = pd.concat([p[["f1", "f2", "feasible"]] for p in parts], ignore_index=True)
    every = every[every["feasible"].astype(bool)]
    ref = np.array([opt["refine"]["reference_point"][o] for o in ("f1", "f2")])
    assert row["hypervolume"] == pytest.approx(hand_hypervolume(every[["f1", "f2"]].to_numpy(float), ref), rel=1e-9)
    md = (folder.path / "replicates.md").read_text()
    assert "Spread over the seeds" in md and f"| {cfg.sample.seed} |" in md
    again = replicates(SMOKE_CONFIG, sets, log=lambda s: None)  # resumable: every stage up to date
    pd.testing.assert_frame_equal(again, table)


@pytest.mark.parametrize("seeds, words", [([], ["replicates.seeds"]), ([1, 1], ["each seed once"])])
def test_bad_seed_lists_are_refused(seeds, words):
    with pytest.raises(ConfigError) as e:
        parse_config({"replicates": {"seeds": seeds}})
    assert "\n" not in str(e.value) and all(w in str(e.value) for w in words)


def test_isu_replicates_command_and_its_bad_input(smoke_run, capsys):
    from pipeline.cli import main

    cfg, folder = smoke_run
    sets = ["--set", f"run.data_dir={cfg.run.data_dir}", "--set", f"replicates.seeds=[{cfg.sample.seed}]"]
    assert main(["replicates", "--config", str(SMOKE_CONFIG), *sets]) == 0
    out = capsys.readouterr().out.strip()
    assert out.endswith("replicates.csv (1 seeds)") and (folder.path / "replicates.csv").exists()
    assert main(["replicates", "--config", str(SMOKE_CONFIG), "--set", "replicates.seeds=[]"]) == 2
    err = capsys.readouterr().err.strip()
    assert "replicates.seeds" in err and "\n" not in err
