"""All file I/O of the pipeline: one run folder per config under ``data/<run>/``.

Every artifact is written atomically (a temporary file renamed into place)
and registered in the run's ``manifest.json`` with the lineage hash of the
config sections it depends on and the package versions it came from. A stage
reading an input checks that hash against the current config and refuses
inputs made under another one, naming the stage to rerun.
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

PACKAGES = ("isu-pipeline", "numpy", "scipy", "scikit-learn", "smt", "pymoo", "pandas", "pyarrow", "joblib",
            "numba", "CoolProp", "matplotlib")

# Which stage writes each artifact (for "rerun `make <stage>`" messages).
PRODUCER = {
    "samples.parquet": "sample",
    "simulations.parquet": "simulate",
    "responses.parquet": "simulate",
    "validation.csv": "fit",
    "predictions.csv": "fit",
    "metamodels": "fit",
    "sobol.csv": "sensitivity",
    "pareto.csv": "optimize",
    "optimum.json": "optimize",
    "verification.csv": "verify",
    "verification_conditions.csv": "verify",
}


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
        m = self.manifest()
        fn(m)
        m["versions"] = package_versions()
        m["config_digest"] = self.config.digest()
        with atomic_path(self.manifest_path) as tmp:
            tmp.write_text(json.dumps(m, indent=2, sort_keys=True))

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
        """Raise ArtifactError unless ``name`` exists and matches the current config."""
        stage = PRODUCER.get(name, "the stage that writes it")
        path = self.path / name
        if not path.exists():
            raise ArtifactError(f"{path} is missing: run `make {stage} CONFIG=...` (or `isu {stage}`) first")
        entry = self.manifest()["artifacts"].get(name)
        if entry is None:
            raise ArtifactError(f"{path} is not in the run's manifest: rerun `make {stage}`")
        expected = self.config.lineage_hash(entry["stage"])
        if entry["lineage"] != expected:
            raise ArtifactError(f"{path} was made under a different config (the settings it depends on changed): "
                                f"rerun `make {entry['stage']}` with this config")
        return path

    def is_current(self, name: str) -> bool:
        try:
            self.check(name)
            return True
        except ArtifactError:
            return False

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
            tmp.write_text(json.dumps(obj, indent=2, default=_json_default))
        self.register(name, stage)
        return path

    def read_json(self, name: str):
        path = self.check(name)
        try:
            return json.loads(path.read_text())
        except json.JSONDecodeError:
            raise ArtifactError(f"{path} is corrupted: rerun `make {PRODUCER.get(name, 'the producing stage')}`") from None

    # -- objects (metamodels) and scratch ----------------------------------
    def write_object(self, name: str, obj):
        """Pickle ``obj`` (joblib) atomically; registered with its folder (``metamodels``)."""
        import joblib

        path = self.path / name
        with atomic_path(path) as tmp:
            joblib.dump(obj, tmp)
        return path

    def read_object(self, name: str):
        import joblib

        path = self.path / name
        try:
            return joblib.load(path)
        except Exception as e:
            raise ArtifactError(f"{path} cannot be read ({type(e).__name__}): rerun `make fit`") from None

    def subdir(self, name: str) -> Path:
        p = self.path / name
        p.mkdir(parents=True, exist_ok=True)
        return p


def _json_default(o):
    import numpy as np

    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return None if not np.isfinite(o) else float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.bool_):
        return bool(o)
    raise TypeError(f"not JSON serialisable: {type(o)}")


class BatchStore:
    """Checkpoints of the simulate stage: one pair of Parquet files per finished batch.

    Batches live under ``simulate_batches/<lineage>-b<batch_size>/``; a change
    of config (lineage) or batch size starts a fresh folder, so a resume never
    mixes batches of two configs.
    """

    def __init__(self, folder: RunFolder, lineage: str, batch_size: int):
        root = folder.path / "simulate_batches"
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
                                    f"has been removed: rerun `make simulate` to recompute it") from None
        return pd.concat(sims, ignore_index=True), pd.concat(resp, ignore_index=True)
