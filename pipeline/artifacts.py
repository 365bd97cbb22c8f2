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

Two writers. The manifest's read-modify-write holds an exclusive lock
(:class:`filelock.FileLock`) on ``.locks/manifest.lock``, so two stages
running at once (two ``isu`` commands on one run folder) never lose each
other's entries. A stage holds ``.locks/<stage>.lock`` while it runs: a second
process running the same stage on the same run folder (a second ``isu run``
in another terminal) waits for the first, saying once which PID it waits
for, and then finds the stage up to date instead of computing it again.
Different stages of one run do not wait for each other. The locks are
filelock's native locks (``flock`` on Unix, on open files; the soft,
marker-file fallback is off): the kernel drops them when their process
ends, also on ``kill -9``, so a lock never outlives its holder.
"""
from __future__ import annotations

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
from filelock import FileLock, Timeout

from . import graph
from . import manifest as _manifest
from .jsonable import jsonable
from .manifest import TMP_SUFFIX, ArtifactError, rerun

__all__ = ["ArtifactError", "RunFolder", "atomic_path", "is_models"]

PACKAGES = ("isu-pipeline", "numpy", "scipy", "scikit-learn", "smt", "pymoo", "pandas", "pyarrow", "joblib",
            "numba", "CoolProp", "matplotlib")

#: Which stage writes each artifact (for "rerun `make <stage>`" messages), from the graph.
PRODUCER = graph.producers()
LOCK_DIR = ".locks"  # in the run folder
SELECTION_FILE = "selection.json"  # in the metamodels folder: response -> chosen model and its scores
#: Inputs read even when changed since written: their reader checks every row (the sample table:
#: :func:`pipeline.stages.simulate.check_samples`, finite and inside the design space).
CHECKED_BY_READER = frozenset({"samples.parquet"})


def is_models(name: str) -> bool:
    """True for the name of a metamodels folder artifact: ``metamodels`` or ``metamodels_<suffix>``."""
    return name == "metamodels" or name.startswith("metamodels_")


def package_versions() -> dict:
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    return out


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


#: Mode of every file written: what ``open()`` would give under the user's umask (mkstemp gives 0600).
FILE_MODE = 0o666 & ~_umask()


@contextmanager
def atomic_path(path: Path):
    """Yield a temporary path next to ``path``; rename it into place on success (mode :data:`FILE_MODE`)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=TMP_SUFFIX, dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, FILE_MODE)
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
        """The manifest (:mod:`pipeline.manifest`), validated; ArtifactError with the remedy when damaged."""
        return _manifest.read(self.manifest_path)

    def _update_manifest(self, fn):
        with _file_lock(self.path / LOCK_DIR / "manifest.lock"):
            remove_temporary(self.path, _manifest.MANIFEST_FILE)  # left by a writer killed mid-write
            m = self.manifest()
            fn(m)
            m["versions"] = package_versions()
            m["config_digest"] = self.config.digest()
            with atomic_path(self.manifest_path) as tmp:
                tmp.write_text(json.dumps(m, indent=2, sort_keys=True))

    @contextmanager
    def stage_lock(self, stage: str, log=print):
        """Hold the run folder's lock of ``stage``; wait (saying once for which PID) while another process has it."""
        with _file_lock(self.path / LOCK_DIR / f"{stage}.lock", on_wait=lambda pid: log(
                f"[{self.config.run.name}] {stage}: waiting for process {pid}, which is running {stage} "
                f"in {self.path}")):
            yield

    def register(self, name: str, stage: str, inputs=None):
        """Record ``name`` as written by ``stage``: its lineage, its files' digests and ``inputs`` (input
        artifact -> :meth:`content` when the stage read it)."""
        lineage = self.config.lineage_hash(stage)
        files = _manifest.artifact_files(self.path, name)

        def fn(m):
            m["artifacts"][name] = {"stage": stage, "lineage": lineage, "files": files, "inputs": dict(inputs or {}),
                                    "written": time.strftime("%Y-%m-%dT%H:%M:%S")}
        self._update_manifest(fn)

    def content(self, name: str) -> str:
        """Digest of the files of ``name`` as they are now (what :meth:`register` records of an input)."""
        return _manifest.content_digest(_manifest.artifact_files(self.path, name))

    def record_timing(self, stage: str, seconds: float):
        def fn(m):
            m.setdefault("timings", {})[stage] = round(seconds, 3)
        self._update_manifest(fn)

    def write_config(self):
        with _file_lock(self.path / LOCK_DIR / "manifest.lock"):
            remove_temporary(self.path, "config.yaml")
            with atomic_path(self.path / "config.yaml") as tmp:
                tmp.write_text(yaml.safe_dump(self.config.model_dump(mode="json"), sort_keys=False))

    # -- checks -----------------------------------------------------------
    def check(self, name: str, current: bool = True):
        """Raise ArtifactError unless ``name`` exists and matches the current config (any, ``current`` False).

        A folder artifact exists when the file that stands for it does
        (:func:`pipeline.graph.make_file`: ``metamodels/selection.json``, ``report/report.html``).
        """
        stage = PRODUCER.get(name, "the stage that writes it")
        path = self.path / name
        if not (self.path / graph.make_file(name)).exists():
            raise ArtifactError(f"{path} is missing: run `make {stage} CONFIG=...` (or `isu {stage}`) first")
        entry = self.manifest()["artifacts"].get(name)
        if entry is None:
            raise ArtifactError(f"{path} is not in the run's manifest: {rerun(stage)}")
        expected = self.config.lineage_hash(entry["stage"])
        if current and entry["lineage"] != expected:
            raise ArtifactError(f"{path} was made under a different config or code (the settings or the code it "
                                f"depends on changed): rerun `make {entry['stage']}` with this config")
        return path

    def changes(self, name: str) -> list[str]:
        """What changed in the files of ``name`` since its stage wrote them (empty: nothing, or no record)."""
        entry = self.manifest()["artifacts"].get(name)
        return _manifest.changed_files(self.path, entry) if entry else []

    def is_current(self, name: str) -> bool:
        """True when ``name`` passes :meth:`check` and its files are the ones its stage wrote (a damaged
        manifest raises: it is no reason to recompute anything)."""
        self.manifest()
        try:
            self.check(name)
        except ArtifactError:
            return False
        return not self.changes(name)

    # -- the companion run (run.companion) ---------------------------------------
    def companion_content(self, name: str) -> str | None:
        """Digest of the companion run's artifact ``name`` (:func:`pipeline.manifest.whole_digest`; its lineage
        is its own config's, not checked here); None also when the config names no companion."""
        companion = getattr(self.config.run, "companion", None)
        return _manifest.whole_digest(Path(self.config.run.data_dir) / companion, name) if companion else None

    def read_companion(self, name: str):
        """The companion run's JSON artifact ``name`` (call when :meth:`companion_content` is not None)."""
        if not name.endswith(".json"):
            raise ArtifactError(f"companion:{name}: only a companion's JSON artifacts can be read")
        return json.loads((Path(self.config.run.data_dir) / self.config.run.companion / name).read_text())

    def damaged(self, name: str, what: str) -> ArtifactError:
        """The error of an artifact that cannot be read: the file, what is wrong, the remedy."""
        stage = PRODUCER.get(name, "the producing stage")
        changed = self.changes(name)
        since = f"; {changed[0]}" if changed else ""
        return ArtifactError(f"{self.path / name} is {what}{since}: {rerun(stage)}")

    # -- any artifact, by name -------------------------------------------------
    def read(self, name: str, current: bool = True):
        """An input artifact's contents by its name's form (checked against the current config if ``current``).

        An artifact whose files changed since its stage wrote them is refused (edited, partly
        overwritten), but those of :data:`CHECKED_BY_READER`, which their reader checks row by row.
        """
        if name.endswith((".parquet", ".csv")):
            value = self.read_table(name, current=current)
        elif name.endswith(".json"):
            value = self.read_json(name, current=current)
        elif is_models(name):
            value = self.read_models(name)
        else:
            raise ArtifactError(f"{name}: a folder of files is an output only; no stage can read it")
        stage = PRODUCER.get(name)
        changed = self.changes(name)
        if changed and stage is not None and name not in CHECKED_BY_READER:
            raise ArtifactError(f"{self.path / name} is not what `{stage}` wrote ({changed[0]}): {rerun(stage)}")
        return value

    def write(self, name: str, value, stage: str, inputs=None):
        """Write and register the output ``name`` of ``stage``, by its name's form (``inputs``: :meth:`register`)."""
        if name.endswith((".parquet", ".csv")):
            return self.write_table(name, value, stage, inputs)
        if name.endswith(".json"):
            return self.write_json(name, value, stage, inputs)
        if is_models(name):
            return self.write_models(name, value, stage, inputs)
        return self.write_files(name, value, stage, inputs)

    # -- tables -----------------------------------------------------------
    def write_table(self, name: str, df: pd.DataFrame, stage: str, inputs=None):
        path = self.path / name
        with atomic_path(path) as tmp:
            if name.endswith(".parquet"):
                df.to_parquet(tmp, index=False)
            else:
                df.to_csv(tmp, index=False)
        self.register(name, stage, inputs)
        return path

    def read_table(self, name: str, columns=None, current: bool = True) -> pd.DataFrame:
        path = self.check(name, current)
        stage = PRODUCER.get(name, "the producing stage")
        try:
            df = pd.read_parquet(path) if name.endswith(".parquet") else pd.read_csv(path)
        except Exception as e:  # pyarrow / pandas raise many types on a damaged file
            raise self.damaged(name, f"corrupted or truncated ({type(e).__name__})") from None
        if columns:
            missing = [c for c in columns if c not in df.columns]
            if missing:
                raise ArtifactError(f"{path} lacks columns {missing}: {rerun(stage)}")
        return df

    def write_json(self, name: str, obj, stage: str, inputs=None):
        path = self.path / name
        with atomic_path(path) as tmp:
            tmp.write_text(json.dumps(jsonable(obj), indent=2))
        self.register(name, stage, inputs)
        return path

    def read_json(self, name: str, current: bool = True):
        path = self.check(name, current)
        try:
            return json.loads(path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            raise self.damaged(name, f"corrupted ({type(e).__name__})") from None

    # -- folders: metamodels, report ---------------------------------------
    def write_models(self, name: str, models: dict, stage: str, inputs=None):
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
        self.register(name, stage, inputs)
        return self.path / name

    def read_models(self, name: str) -> dict:
        """Response -> fitted model of a folder written by :meth:`write_models`."""
        self.check(name)
        path = self.path / name / SELECTION_FILE
        try:
            selection = json.loads(path.read_text())
            if not isinstance(selection, dict):
                raise TypeError(f"a {type(selection).__name__}, not a mapping")
        except (OSError, ValueError, TypeError) as e:
            raise self.damaged(name, f"unreadable: {path.name} {e}") from None
        return {r: self.read_object(name, f"{name}/{r}.joblib") for r in selection}

    def write_files(self, name: str, files: dict, stage: str, inputs=None):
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
        self.register(name, stage, inputs)
        return folder

    def write_object(self, name: str, obj):
        """Pickle ``obj`` (joblib) atomically; registered with its folder (``metamodels``)."""
        import joblib

        path = self.path / name
        with atomic_path(path) as tmp:
            joblib.dump(obj, tmp)
        return path

    def read_object(self, artifact: str, name: str):
        """Unpickle the file ``name`` of the folder artifact ``artifact`` (written by :meth:`write_object`)."""
        import joblib

        path = self.path / name
        try:
            return joblib.load(path)
        except Exception as e:
            raise self.damaged(artifact, f"unreadable: {name} ({type(e).__name__})") from None

    def subdir(self, name: str) -> Path:
        p = self.path / name
        p.mkdir(parents=True, exist_ok=True)
        return p


@contextmanager
def _file_lock(path: Path, on_wait=None):
    """Hold an exclusive lock on ``path`` (created if missing) for the block.

    When another process holds it, ``on_wait(pid)`` is called once with the
    PID that process wrote into the file, then this waits until the lock is
    free. The lock is filelock's native one with the file kept in place
    (``preserve_lock_file``: no soft fallback, so the kernel releases the
    lock when the holder's file is closed or the holder dies).
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    lock = FileLock(path, preserve_lock_file=True, on_acquired=_write_pid)
    try:
        lock.acquire(blocking=False)
    except Timeout:
        if on_wait is not None:
            on_wait(_holder(path))
        lock.acquire()
    try:
        yield
    finally:
        lock.release()


def _write_pid(fd: int):
    """Write this process's PID into the lock file just acquired (what a waiter reports)."""
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)


def _holder(path: Path) -> str:
    """The PID written into a lock file by its holder, or "(unknown PID)"."""
    try:
        return path.read_text(errors="replace").strip() or "(unknown PID)"
    except OSError:
        return "(unknown PID)"


def remove_temporary(folder: Path, name: str = "*"):
    """Remove the temporary files of unfinished atomic writes of ``name`` in ``folder`` (a writer killed
    mid-write leaves its ``.<name>.<random>.tmp``); call it only while no one else writes ``name`` there."""
    for p in folder.glob(f".{name}.*{TMP_SUFFIX}"):
        p.unlink(missing_ok=True)

