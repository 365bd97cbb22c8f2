"""All file I/O of the pipeline: one run folder per config under ``data/<run>/``.

Every artifact is written atomically (a temporary file renamed into place)
and registered in the run's ``manifest.json`` with the lineage hash of the
config sections it depends on and the package versions it came from. A stage
reading an input checks that hash against the current config and refuses
inputs made under another one, naming the stage to rerun.

What an artifact holds follows from its name (:meth:`RunFolder.read`,
:meth:`RunFolder.write`): ``*.parquet`` and ``*.csv`` a DataFrame, ``*.json``
a JSON-able dict, ``metamodels`` (and any ``metamodels_<suffix>``, e.g.
``metamodels_initial``) a folder of joblib files with ``selection.json``, any
other name without extension a folder of files (the report).

Two writers. The manifest's read-modify-write holds an exclusive
``fcntl.flock`` on ``.locks/manifest.lock``, so two stages running at once
(``make -j2`` runs sensitivity and optimize together) never lose each other's
entries. A stage holds ``.locks/<stage>.lock`` while it runs: a second
process running the same stage on the same run folder (a second ``isu run``
in another terminal) waits for the first, saying once which PID it waits
for, and then finds the stage up to date instead of computing it again.
Different stages of one run do not wait for each other. The locks are
``flock`` locks on open files: the kernel drops them when their process
ends, also on ``kill -9``, so a lock never outlives its holder.
"""
from __future__ import annotations

import fcntl
import json
import os
import platform
import tempfile
import time
from contextlib import contextmanager
from importlib import metadata
from pathlib import Path

import pandas as pd
import yaml

from . import graph
from .jsonable import jsonable

PACKAGES = ("isu-pipeline", "numpy", "scipy", "scikit-learn", "smt", "pymoo", "pandas", "pyarrow", "joblib",
            "numba", "CoolProp", "matplotlib")

#: Which stage writes each artifact (for "rerun `make <stage>`" messages), from the graph.
PRODUCER = graph.producers()
LOCK_DIR = ".locks"  # in the run folder
SELECTION_FILE = "selection.json"  # in the metamodels folder: response -> chosen model and its scores


def is_models(name: str) -> bool:
    """True for the name of a metamodels folder artifact: ``metamodels`` or ``metamodels_<suffix>``."""
    return name == "metamodels" or name.startswith("metamodels_")


class ArtifactError(RuntimeError):
    """A missing, corrupted or stale artifact (the message says which stage to rerun)."""


def package_versions() -> dict:
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    return out


@contextmanager
def atomic_path(path: Path):
    """Yield a temporary path next to ``path``; rename it into place on success."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


class RunFolder:
    """The folder of one run: its artifacts, manifest and effective config."""

    def __init__(self, config):
        self.config = config
        self.path = Path(config.run.data_dir) / config.run.name
        self.path.mkdir(parents=True, exist_ok=True)

    # -- manifest ---------------------------------------------------------
    @property
    def manifest_path(self) -> Path:
        return self.path / "manifest.json"

    def manifest(self) -> dict:
        if not self.manifest_path.exists():
            return {"artifacts": {}, "timings": {}}
        try:
            return json.loads(self.manifest_path.read_text())
        except json.JSONDecodeError:
            raise ArtifactError(f"{self.manifest_path} is corrupted; rerun the study (`make all`)") from None

    def _update_manifest(self, fn):
        with _flock(self.path / LOCK_DIR / "manifest.lock"):
            m = self.manifest()
            fn(m)
            m["versions"] = package_versions()
            m["config_digest"] = self.config.digest()
            with atomic_path(self.manifest_path) as tmp:
                tmp.write_text(json.dumps(m, indent=2, sort_keys=True))

    @contextmanager
    def stage_lock(self, stage: str, log=print):
        """Hold the run folder's lock of ``stage``; wait (saying once for which PID) while another process has it."""
        with _flock(self.path / LOCK_DIR / f"{stage}.lock", on_wait=lambda pid: log(
                f"[{self.config.run.name}] {stage}: waiting for process {pid}, which is running {stage} "
                f"in {self.path}")):
            yield

    def register(self, name: str, stage: str):
        lineage = self.config.lineage_hash(stage)

        def fn(m):
            m["artifacts"][name] = {"stage": stage, "lineage": lineage,
                                    "written": time.strftime("%Y-%m-%dT%H:%M:%S")}
        self._update_manifest(fn)

    def record_timing(self, stage: str, seconds: float):
        def fn(m):
            m.setdefault("timings", {})[stage] = round(seconds, 3)
        self._update_manifest(fn)

    def write_config(self):
        with atomic_path(self.path / "config.yaml") as tmp:
            tmp.write_text(yaml.safe_dump(self.config.model_dump(mode="json"), sort_keys=False))

    # -- checks -----------------------------------------------------------
    def check(self, name: str):
        """Raise ArtifactError unless ``name`` exists and matches the current config.

        A folder artifact exists when the file that stands for it does
        (:func:`pipeline.graph.make_file`: ``metamodels/selection.json``, ``report/report.html``).
        """
        stage = PRODUCER.get(name, "the stage that writes it")
        path = self.path / name
        if not (self.path / graph.make_file(name)).exists():
            raise ArtifactError(f"{path} is missing: run `make {stage} CONFIG=...` (or `isu {stage}`) first")
        entry = self.manifest()["artifacts"].get(name)
        if entry is None:
            raise ArtifactError(f"{path} is not in the run's manifest: rerun `make {stage}`")
        expected = self.config.lineage_hash(entry["stage"])
        if entry["lineage"] != expected:
            raise ArtifactError(f"{path} was made under a different config or code (the settings or the code it "
                                f"depends on changed): rerun `make {entry['stage']}` with this config")
        return path

    def is_current(self, name: str) -> bool:
        try:
            self.check(name)
            return True
        except ArtifactError:
            return False

    # -- any artifact, by name -------------------------------------------------
    def read(self, name: str):
        """An input artifact's contents (checked against the current config), by its name's form."""
        if name.endswith((".parquet", ".csv")):
            return self.read_table(name)
        if name.endswith(".json"):
            return self.read_json(name)
        if is_models(name):
            return self.read_models(name)
        raise ArtifactError(f"{name}: a folder of files is an output only; no stage can read it")

    def write(self, name: str, value, stage: str):
        """Write and register the output ``name`` of ``stage``, by its name's form."""
        if name.endswith((".parquet", ".csv")):
            return self.write_table(name, value, stage)
        if name.endswith(".json"):
            return self.write_json(name, value, stage)
        if is_models(name):
            return self.write_models(name, value, stage)
        return self.write_files(name, value, stage)

    # -- tables -----------------------------------------------------------
    def write_table(self, name: str, df: pd.DataFrame, stage: str):
        path = self.path / name
        with atomic_path(path) as tmp:
            if name.endswith(".parquet"):
                df.to_parquet(tmp, index=False)
            else:
                df.to_csv(tmp, index=False)
        self.register(name, stage)
        return path

    def read_table(self, name: str, columns=None) -> pd.DataFrame:
        path = self.check(name)
        stage = PRODUCER.get(name, "the producing stage")
        try:
            df = pd.read_parquet(path) if name.endswith(".parquet") else pd.read_csv(path)
        except Exception as e:  # pyarrow / pandas raise many types on a damaged file
            raise ArtifactError(f"{path} is corrupted or truncated ({type(e).__name__}): rerun `make {stage}`") from None
        if columns:
            missing = [c for c in columns if c not in df.columns]
            if missing:
                raise ArtifactError(f"{path} lacks columns {missing}: rerun `make {stage}`")
        return df

    def write_json(self, name: str, obj, stage: str):
        path = self.path / name
        with atomic_path(path) as tmp:
            tmp.write_text(json.dumps(jsonable(obj), indent=2))
        self.register(name, stage)
        return path

    def read_json(self, name: str):
        path = self.check(name)
        try:
            return json.loads(path.read_text())
        except json.JSONDecodeError:
            raise ArtifactError(f"{path} is corrupted: rerun `make {PRODUCER.get(name, 'the producing stage')}`") from None

    # -- folders: metamodels, report ---------------------------------------
    def write_models(self, name: str, models: dict, stage: str):
        """A folder of fitted models: ``<response>.joblib`` each and ``selection.json``.

        ``selection.json`` holds ``models.selection`` when the mapping has one
        (:class:`pipeline.stages.fit.Metamodels`), else each model's ``name``.
        """
        self.subdir(name)
        for response, model in models.items():
            self.write_object(f"{name}/{response}.joblib", model)
        selection = getattr(models, "selection", None) or {
            r: {"model": getattr(m, "name", type(m).__name__)} for r, m in models.items()}
        with atomic_path(self.path / name / SELECTION_FILE) as tmp:
            tmp.write_text(json.dumps(jsonable(selection), indent=2))
        self.register(name, stage)
        return self.path / name

    def read_models(self, name: str) -> dict:
        """Response -> fitted model of a folder written by :meth:`write_models`."""
        self.check(name)
        path = self.path / name / SELECTION_FILE
        try:
            selection = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError):
            raise ArtifactError(f"{path} is missing or corrupted: rerun `make {PRODUCER.get(name, 'fit')}`") from None
        return {r: self.read_object(f"{name}/{r}.joblib", stage=PRODUCER.get(name, "fit")) for r in selection}

    def write_files(self, name: str, files: dict, stage: str):
        """A folder of files: file name -> bytes, str (UTF-8 text) or DataFrame (CSV)."""
        folder = self.subdir(name)
        for fname, content in files.items():
            with atomic_path(folder / fname) as tmp:
                if isinstance(content, bytes):
                    tmp.write_bytes(content)
                elif isinstance(content, str):
                    tmp.write_text(content, encoding="utf-8")
                elif isinstance(content, pd.DataFrame):
                    content.to_csv(tmp, index=False)
                else:
                    raise TypeError(f"{name}/{fname}: cannot write a {type(content).__name__} "
                                    "(bytes, str or DataFrame)")
        self.register(name, stage)
        return folder

    def write_object(self, name: str, obj):
        """Pickle ``obj`` (joblib) atomically; registered with its folder (``metamodels``)."""
        import joblib

        path = self.path / name
        with atomic_path(path) as tmp:
            joblib.dump(obj, tmp)
        return path

    def read_object(self, name: str, stage: str = "fit"):
        import joblib

        path = self.path / name
        try:
            return joblib.load(path)
        except Exception as e:
            raise ArtifactError(f"{path} cannot be read ({type(e).__name__}): rerun `make {stage}`") from None

    def subdir(self, name: str) -> Path:
        p = self.path / name
        p.mkdir(parents=True, exist_ok=True)
        return p


@contextmanager
def _flock(path: Path, on_wait=None):
    """Hold an exclusive ``flock`` on ``path`` (created if missing) for the block.

    When another process holds it, ``on_wait(pid)`` is called once with the
    PID it wrote into the file, then this blocks until the lock is free. The
    kernel releases the lock when the holder's file is closed or the holder
    dies.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            if on_wait is not None:
                on_wait(os.pread(fd, 32, 0).decode(errors="replace").strip() or "(unknown PID)")
            fcntl.flock(fd, fcntl.LOCK_EX)
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield
    finally:
        os.close(fd)  # releases the lock


class BatchStore:
    """Checkpoints of the simulate stage: one pair of Parquet files per finished batch.

    Batches live under ``<root>/<lineage>-b<batch_size>/`` (``root``
    ``simulate_batches``; the refine stage's rounds: :class:`RoundStores`); a
    change of config (lineage) or batch size starts a fresh folder, so a resume
    never mixes batches of two configs. ``stage`` is named in error messages.
    """

    def __init__(self, folder: RunFolder, lineage: str, batch_size: int, root: str = "simulate_batches",
                 stage: str = "simulate"):
        root = folder.path / root
        self.stage = stage
        self.dir = root / f"{lineage}-b{batch_size}"
        self.dir.mkdir(parents=True, exist_ok=True)
        for other in root.iterdir():
            if other.is_dir() and other != self.dir:
                import shutil

                shutil.rmtree(other, ignore_errors=True)

    def _paths(self, b):
        return self.dir / f"sims_{b:05d}.parquet", self.dir / f"resp_{b:05d}.parquet"

    def done(self) -> set:
        # The responses file is written last: a batch is done when it exists.
        return {int(p.stem.split("_")[1]) for p in self.dir.glob("resp_*.parquet")}

    def save(self, b, sims: pd.DataFrame, resp: pd.DataFrame):
        ps, pr = self._paths(b)
        with atomic_path(ps) as tmp:
            sims.to_parquet(tmp, index=False)
        with atomic_path(pr) as tmp:
            resp.to_parquet(tmp, index=False)

    def load(self, batch_ids):
        sims, resp = [], []
        for b in batch_ids:
            ps, pr = self._paths(b)
            try:
                sims.append(pd.read_parquet(ps))
                resp.append(pd.read_parquet(pr))
            except Exception as e:
                for p in (ps, pr):
                    p.unlink(missing_ok=True)
                raise ArtifactError(f"checkpoint batch {b} in {self.dir} was damaged ({type(e).__name__}) and "
                                    f"has been removed: rerun `make {self.stage}` to recompute it") from None
        return pd.concat(sims, ignore_index=True), pd.concat(resp, ignore_index=True)


class RoundStores:
    """Checkpoints of the refine stage: a :class:`BatchStore` per round.

    Round k's batches live under
    ``refine_batches/<lineage>/round_<k>/<plan>-b<batch_size>/``, ``plan`` a
    digest of the designs the round simulates: a rerun after an interrupt plans
    the same designs (the stage is deterministic) and resumes them, another plan
    starts afresh (its round's other folders are removed). The folders of other
    lineages are removed when the stage starts.
    """

    ROOT = "refine_batches"

    def __init__(self, folder: RunFolder, lineage: str):
        import shutil

        self.folder, self.lineage = folder, lineage
        root = folder.path / self.ROOT
        (root / lineage).mkdir(parents=True, exist_ok=True)
        for other in root.iterdir():
            if other.is_dir() and other.name != lineage:
                shutil.rmtree(other, ignore_errors=True)

    def round(self, k: int, plan: str, batch_size: int) -> BatchStore:
        """The store of round ``k`` (from 1) for the designs digested as ``plan``."""
        return BatchStore(self.folder, plan, batch_size, root=f"{self.ROOT}/{self.lineage}/round_{k:03d}",
                          stage="refine")
