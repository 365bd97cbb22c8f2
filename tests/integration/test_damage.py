"""Damaged files in a real run folder (configs/smoke.yaml, the real model): each gives one line naming
the file, what is wrong and a remedy, exits non-zero, destroys nothing computed, and the remedy works."""
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.problems import problem_of
from pipeline.artifacts import FILE_MODE, RunFolder
from pipeline.cli import main
from pipeline.config import load_config
from pipeline.runner import up_to_date

ROOT = Path(__file__).resolve().parents[2]
SMOKE = ROOT / "configs" / "smoke.yaml"


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    """A run folder after sample and simulate (its checkpoints included)."""
    data = tmp_path_factory.mktemp("damage_ref")
    assert main(["sample", "--config", str(SMOKE), "--set", f"run.data_dir={data}"]) == 0
    assert main(["simulate", "--config", str(SMOKE), "--set", f"run.data_dir={data}"]) == 0
    return data / "smoke"


@pytest.fixture
def run(simulated, tmp_path):
    """A copy of the simulated run folder; ``run.isu(stage, *args)`` runs the CLI on it."""
    shutil.copytree(simulated, tmp_path / "smoke")

    class Run:
        path = tmp_path / "smoke"
        args = ["--config", str(SMOKE), "--set", f"run.data_dir={tmp_path}"]

        def isu(self, stage, *extra):
            return main([stage, *self.args, *extra])

        def batches(self):
            return next((self.path / "simulate_batches").iterdir())

    return Run()


def _error_line(capsys):
    """The one error line of a failed command (the stage's progress lines aside), with no traceback."""
    err = capsys.readouterr().err
    assert "Traceback" not in err
    errors = [line for line in err.splitlines() if line.startswith("isu:")]
    assert len(errors) == 1, err
    return errors[0]


def _same_table(a, b):
    pd.testing.assert_frame_equal(pd.read_parquet(a), pd.read_parquet(b))


def test_truncated_responses_names_a_remedy_that_works(run, simulated, capsys):
    """Refused with `isu simulate`; --skip-current (make, isu run) no longer calls simulate up to date."""
    path = run.path / "responses.parquet"
    path.write_bytes(path.read_bytes()[:300])
    assert run.isu("fit") == 1
    line = _error_line(capsys)
    assert str(path) in line and "truncated" in line and "300 bytes" in line
    assert f"`isu simulate --config {SMOKE}" in line
    assert not up_to_date("simulate", RunFolder(load_config(SMOKE, run.args[3:4])))
    assert run.isu("simulate", "--skip-current") == 0  # the remedy: from the checkpoints, nothing recomputed
    assert "up to date" not in capsys.readouterr().err
    _same_table(path, simulated / "responses.parquet")
    assert run.isu("simulate", "--skip-current") == 0 and "up to date" in capsys.readouterr().err


@pytest.mark.parametrize("text", ["[1, 2]", "{}", '{"artifacts": []}', "null", "{garbage", '{"artifacts": {"x": 1}}'])
def test_damaged_manifest_names_the_file_and_the_remedy_works(run, simulated, capsys, text):
    manifest = run.path / "manifest.json"
    manifest.write_text(text)
    assert run.isu("simulate", "--skip-current") == 1
    line = _error_line(capsys)
    assert str(manifest) in line and f"mv {manifest} {manifest}.damaged" in line
    assert manifest.read_text() == text  # nothing rewritten
    os.rename(manifest, f"{manifest}.damaged")  # the remedy, then the stages again
    assert run.isu("sample", "--skip-current") == 0 and run.isu("simulate", "--skip-current") == 0
    _same_table(run.path / "responses.parquet", simulated / "responses.parquet")


def test_deleted_or_damaged_checkpoints_are_recomputed_in_one_run(run, simulated, capsys):
    """A deleted sims_* file and a truncated resp_* file: one run ends with the same result, the damaged
    batch set aside (not deleted), a stray temporary file of a killed write removed."""
    d = run.batches()
    (d / "sims_00002.parquet").unlink()
    resp4 = d / "resp_00004.parquet"
    resp4.write_bytes(resp4.read_bytes()[:100])
    (d / ".sims_00005.parquet.x1y2.tmp").write_bytes(b"half a file")
    assert run.isu("simulate") == 0
    err = capsys.readouterr().err
    assert "1 unreadable [4]" in err
    assert (d / "resp_00004.parquet.damaged").stat().st_size == 100  # set aside, not deleted
    assert not list(d.glob("*.tmp")) and (d / "sims_00002.parquet").exists()
    _same_table(run.path / "responses.parquet", simulated / "responses.parquet")
    _same_table(run.path / "simulations.parquet", simulated / "simulations.parquet")


@pytest.mark.parametrize("value, words", [(np.inf, "is not finite"), (np.nan, "is not finite"),
                                          (1.0, "is not in design_space.Dz = [0.002, 0.006]")])
def test_sample_table_with_an_impossible_design_is_refused_with_the_row(run, simulated, capsys, value, words):
    samples = run.path / "samples.parquet"
    df = pd.read_parquet(samples)
    df.loc[3, "Dz"] = value
    df.to_parquet(samples, index=False)
    before = sorted(p.name for p in run.batches().iterdir())
    assert run.isu("simulate") == 1
    line = _error_line(capsys)
    assert "samples.parquet row 3 (sample_id 3): Dz=" in line and words in line and "`isu sample" in line
    assert sorted(p.name for p in run.batches().iterdir()) == before  # no checkpoint touched
    assert run.isu("sample", "--skip-current") == 0 and run.isu("simulate", "--skip-current") == 0  # the remedy
    _same_table(run.path / "responses.parquet", simulated / "responses.parquet")


def test_checkpoints_are_keyed_on_their_designs(run, simulated):
    """A sample table that changed under the same config reuses only the batches whose designs it still holds."""
    from pipeline.checkpoints import BatchStore
    from pipeline.evaluation import simulate

    cfg = load_config(SMOKE, [run.args[3]])
    samples = pd.read_parquet(run.path / "samples.parquet")
    samples.loc[samples["sample_id"] == 7, "Dz"] = 0.004  # batch 1 (ids 5-9)
    store = BatchStore(RunFolder(cfg), cfg.lineage_hash("simulate"), cfg.simulate.batch_size)
    lines = []
    _, resp = simulate(samples, cfg.simulate.model_copy(update={"n_jobs": 1}), problem_of(cfg), store,
                       log=lines.append)
    assert lines and "1 made from other designs than the sample table's [1]" in lines[0]
    old = pd.read_parquet(simulated / "responses.parquet")
    changed = resp["sample_id"].between(5, 9)
    assert resp.loc[resp["sample_id"] == 7, "Dz"].item() == 0.004
    assert resp.loc[resp["sample_id"] == 7, "f1"].item() != old.loc[old["sample_id"] == 7, "f1"].item()
    pd.testing.assert_frame_equal(resp[~changed].reset_index(drop=True), old[~changed].reset_index(drop=True))
    assert (store.dir / "resp_00001.parquet.damaged").exists()


def test_damaged_downstream_artifacts_name_their_stage(smoke_run, tmp_path, capsys):
    """JSON, CSV and a metamodel file of a whole run: one line each, and the producing stage is no longer
    up to date, so the remedy it names (`isu <stage>`, `isu run`) recomputes it."""
    cfg0, folder0 = smoke_run
    shutil.copytree(folder0.path, tmp_path / "smoke")
    args = ["--config", str(SMOKE), "--set", f"run.data_dir={tmp_path}"]
    folder = RunFolder(load_config(SMOKE, [f"run.data_dir={tmp_path}"]))
    damage = [("optimum.json", "verify", "refine", lambda p: p.write_text("{not json")),
              ("validation.csv", "report", "fit", lambda p: p.write_bytes(b"")),
              ("metamodels/f1.joblib", "sensitivity", "refine", lambda p: p.write_bytes(p.read_bytes()[:50]))]
    for name, reader, producer, spoil in damage:
        spoil(folder.path / name)
        code = main([reader, *args])
        line = _error_line(capsys)
        assert code == 1 and name.split("/")[-1] in line and f"`isu {producer}" in line, line
        assert not up_to_date(producer, folder)
    shutil.copy(folder0.path / "optimum.json", folder.path / "optimum.json")  # the file as written: current again
    assert folder.is_current("optimum.json")


def test_artifacts_get_the_users_umask(simulated):
    mask = os.umask(0o022)
    os.umask(mask)
    assert FILE_MODE == 0o666 & ~mask
    for p in [simulated / "manifest.json", simulated / "responses.parquet", *next(
            (simulated / "simulate_batches").iterdir()).iterdir()]:
        assert p.stat().st_mode & 0o777 == FILE_MODE, p


def test_unwritable_run_folder_is_one_line_naming_it(tmp_path, capsys):
    if os.geteuid() == 0:  # root writes through permissions: a run folder that cannot be a folder
        (tmp_path / "data").write_text("a file where the data folder should be")
        data = tmp_path / "data"
    else:
        data = tmp_path / "ro"
        data.mkdir(mode=0o555)
    assert main(["sample", "--config", str(SMOKE), "--set", f"run.data_dir={data}"]) == 1
    line = _error_line(capsys)
    assert f"cannot write {data}" in line and "run.data_dir" in line


def _workers(pid):
    """The loky worker processes among the children of ``pid`` (not loky's resource trackers)."""
    out = set()
    for task in Path(f"/proc/{pid}/task").iterdir():
        for c in (task / "children").read_text().split():
            try:
                if b"popen_loky_posix" in Path(f"/proc/{c}/cmdline").read_bytes():
                    out.add(int(c))
            except FileNotFoundError:
                pass
    return out


def _alive(pids):
    alive = set()
    for p in pids:
        try:
            if Path(f"/proc/{p}/stat").read_text().split(")")[-1].split()[0] != "Z":
                alive.add(p)
        except FileNotFoundError:
            pass
    return alive


def _gone_within(pids, seconds):
    t0 = time.monotonic()
    while _alive(pids) and time.monotonic() - t0 < seconds:
        time.sleep(0.2)
    return not _alive(pids)


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="reads the process tree from /proc")
@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 130), (signal.SIGKILL, -9)])
def test_workers_stop_with_their_run(tmp_path, sig, code):
    """SIGTERM: exit 130 and the workers stopped; kill -9: the workers follow within seconds (they idled
    for minutes, or finished their batch, before)."""
    args = ["--config", str(SMOKE), "--set", f"run.data_dir={tmp_path}", "--set", "sample.n_samples=80"]
    cli = [sys.executable, "-m", "pipeline.cli"]
    assert subprocess.run([*cli, "sample", *args], cwd=ROOT, capture_output=True).returncode == 0
    err = tmp_path / "stderr.txt"
    with open(err, "w") as f:  # a file, not a pipe: loky's resource trackers may hold it a while
        p = subprocess.Popen([*cli, "simulate", *args], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=f)
    try:
        t0, workers = time.monotonic(), set()
        while time.monotonic() - t0 < 60 and len(workers) < 2:
            time.sleep(0.2)
            workers = _workers(p.pid)
        time.sleep(1.0)  # the workers start computing
        assert len(workers) == 2 and p.poll() is None
        p.send_signal(sig)
        assert p.wait(timeout=30) == code
    finally:
        if p.poll() is None:
            p.kill()
    assert "Traceback" not in err.read_text()
    assert _gone_within(workers, 10), f"{sig!r}: workers {_alive(workers)} outlive their run"


def test_edited_derived_table_is_refused_and_its_stage_reruns(run, simulated, capsys):
    """Non-finite values written into responses.parquet (a valid file): refused before fit sees them."""
    path = run.path / "responses.parquet"
    df = pd.read_parquet(path)
    df.loc[2, "f1"] = np.inf
    df.to_parquet(path, index=False)
    assert run.isu("fit") == 1
    line = _error_line(capsys)
    assert str(path) in line and "not what `simulate` wrote" in line and "`isu simulate" in line
    assert run.isu("simulate", "--skip-current") == 0  # the remedy: rewritten from the checkpoints
    _same_table(path, simulated / "responses.parquet")
