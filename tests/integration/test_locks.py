"""Two writers on one run folder (issue 7, part 7), with the real pipeline on configs/smoke.yaml:
stages running at once keep every manifest entry, a second writer of a stage waits for the first
(naming its PID) and then skips the work, and a lock never outlives a killed process."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pipeline.artifacts import RunFolder
from pipeline.config import load_config
from pipeline.runner import run_stage

ROOT = Path(__file__).resolve().parents[2]
SMOKE = ROOT / "configs" / "smoke.yaml"
FAST = ["fit.candidates=[quadratic,rbf]", "refine.max_rounds=1"]  # cheap metamodels, one infill round

REGISTER = """
import sys
from pipeline.artifacts import RunFolder
from pipeline.config import load_config
folder = RunFolder(load_config(sys.argv[1], [f"run.data_dir={sys.argv[2]}"]))
for k in range(int(sys.argv[4])):
    folder.register(f"writer{sys.argv[3]}_{k}.csv", "sample")
"""


def _isu(*args):
    return subprocess.Popen([sys.executable, "-m", "pipeline.cli", *args], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _manifest(path):
    return json.loads((path / "manifest.json").read_text())


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    """A smoke run folder up to the refine stage (one round)."""
    tmp = tmp_path_factory.mktemp("locks")
    cfg = load_config(SMOKE, overrides=[f"run.data_dir={tmp}", *FAST])
    for stage in ("sample", "simulate", "fit", "optimize", "refine"):
        run_stage(stage, cfg, log=lambda s: None)
    return tmp


def test_two_stages_at_once_both_register_their_artifacts(fitted):
    """What `make -j2 all` does: sensitivity and verify in two processes on one run folder."""
    sets = ["--set", f"run.data_dir={fitted}", *(a for o in FAST for a in ("--set", o))]
    procs = [_isu(stage, "--config", str(SMOKE), *sets) for stage in ("sensitivity", "verify")]
    results = [p.communicate(timeout=300) for p in procs]
    for p, (_, err) in zip(procs, results):
        assert p.returncode == 0, err
    m = _manifest(fitted / "smoke")
    assert {"samples.parquet", "simulations.parquet", "responses.parquet", "validation.csv", "predictions.csv",
            "metamodels_initial", "metamodels", "sobol.csv", "pareto.csv", "optimum.json", "verification.csv"
            } <= set(m["artifacts"])
    assert {"sensitivity", "verify"} <= set(m["timings"])


def test_concurrent_manifest_updates_lose_nothing(tmp_path):
    """Four processes register 15 artifacts each at once; without the lock most entries are lost."""
    n_writers, per_writer = 4, 15
    procs = [subprocess.Popen([sys.executable, "-c", REGISTER, str(SMOKE), str(tmp_path), str(i), str(per_writer)],
                              cwd=ROOT, stderr=subprocess.PIPE, text=True) for i in range(n_writers)]
    for p in procs:
        _, err = p.communicate(timeout=120)
        assert p.returncode == 0, err
    names = set(_manifest(tmp_path / "smoke")["artifacts"])
    assert names == {f"writer{i}_{k}.csv" for i in range(n_writers) for k in range(per_writer)}


def test_a_second_writer_of_a_stage_waits_names_the_holder_then_skips(fitted):
    sets = ["--set", f"run.data_dir={fitted}", *(a for o in FAST for a in ("--set", o))]
    cfg = load_config(SMOKE, overrides=[f"run.data_dir={fitted}", *FAST])
    run_stage("sensitivity", cfg, log=lambda s: None)
    folder = RunFolder(cfg)
    with folder.stage_lock("sensitivity"):
        p = _isu("sensitivity", "--config", str(SMOKE), *sets, "--skip-current")
        first = p.stderr.readline()  # blocks until the waiting process says whom it waits for
        assert f"waiting for process {os.getpid()}" in first and "sensitivity" in first
        time.sleep(0.5)
        assert p.poll() is None  # still waiting while the lock is held
    out, err = p.communicate(timeout=120)
    assert p.returncode == 0, err
    assert "up to date, skipped" in err  # the first writer's outputs are current: no second computation


def test_a_lock_dies_with_its_killed_process(tmp_path):
    cfg = load_config(SMOKE, overrides=[f"run.data_dir={tmp_path}"])
    holder = subprocess.Popen([sys.executable, "-c", (
        "import sys, time\n"
        "from pipeline.artifacts import RunFolder\nfrom pipeline.config import load_config\n"
        f"folder = RunFolder(load_config({str(SMOKE)!r}, ['run.data_dir={tmp_path}']))\n"
        "with folder.stage_lock('simulate'):\n    print('locked', flush=True)\n    time.sleep(600)\n")],
        cwd=ROOT, stdout=subprocess.PIPE, text=True, start_new_session=True)
    assert holder.stdout.readline().strip() == "locked"
    os.killpg(holder.pid, signal.SIGKILL)
    holder.communicate(timeout=30)
    waited = []
    with RunFolder(cfg).stage_lock("simulate", log=waited.append):
        pass
    assert waited == []  # free at once: nobody holds it any more
