"""The run folder's ``manifest.json``: its schema, read strictly, and the digests of what it lists.

For each artifact the manifest holds the stage that wrote it, the lineage
hash (config sections and code) it was made under, when it was written, the
size and SHA-256 of each of its files (``files``) and the content digests of
the inputs it was made from (``inputs``). A file whose size or digest no
longer matches (truncated, edited, partly overwritten) makes its artifact not
current, so ``isu run`` and ``--skip-current`` run its stage again instead of
calling it up to date. A manifest of the wrong shape is refused when read, as
a config is: one line naming the file, what is wrong and what to do.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Optional

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from . import graph

MANIFEST_FILE = "manifest.json"
TMP_SUFFIX = ".tmp"  # atomic writes' temporary files: ``.<name>.<random>.tmp`` next to their target
_DIGEST_CACHE: dict = {}  # (path, size, mtime_ns) -> SHA-256: a file is hashed once per change


class ArtifactError(RuntimeError):
    """A missing, damaged or stale artifact (the message says what to do)."""


def rerun(stage: str) -> str:
    """The remedy that recomputes the outputs of ``stage``, whatever make thinks of their dates."""
    if graph.node(stage).on_demand:
        return f"rerun `isu {stage} --config CONFIG`"
    return f"rerun `isu {stage} --config CONFIG` (or `make all`; `make {stage}` goes by file dates and may skip it)"


class FileDigest(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    size: int = Field(ge=0)
    sha256: str


class ArtifactEntry(BaseModel):
    model_config = ConfigDict(extra="ignore", frozen=True)
    stage: str
    lineage: str
    written: str = ""
    files: dict[str, FileDigest] = Field(default_factory=dict)  # path in the run folder -> its digest
    inputs: dict[str, str] = Field(default_factory=dict)  # input artifact -> its content digest when read


class Manifest(BaseModel):
    model_config = ConfigDict(extra="ignore")
    artifacts: dict[str, ArtifactEntry]
    timings: dict[str, float] = Field(default_factory=dict)
    versions: dict[str, str] = Field(default_factory=dict)
    config_digest: Optional[str] = None


def empty() -> dict:
    return {"artifacts": {}, "timings": {}}


def read(path: Path) -> dict:
    """The manifest at ``path`` as a dict (an empty one when the file does not exist).

    Raises ArtifactError naming the file, the problem and the remedy when it is not JSON or not of the
    manifest's shape.
    """
    if not path.exists():
        return empty()
    remedy = (f"move it aside (`mv {path} {path}.damaged`) and rerun `make all`: every stage then runs again, "
              "simulate from its checkpoints")
    try:
        raw = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ArtifactError(f"{path} is not valid JSON ({type(e).__name__} at character {getattr(e, 'pos', 0)}): "
                            f"{remedy}") from None
    try:
        return Manifest.model_validate(raw).model_dump(mode="json")
    except ValidationError as err:
        e = err.errors()[0]
        where = ".".join(str(p) for p in e["loc"]) or "the top level"
        raise ArtifactError(f"{path} has the wrong shape ({where}: {e['msg']}; got {_short(raw)}): "
                            f"{remedy}") from None


def _short(value, width=40) -> str:
    text = json.dumps(value)
    return text if len(text) <= width else text[:width - 3] + "..."


def file_digest(path: Path) -> dict:
    """``{"size", "sha256"}`` of the file at ``path``."""
    st = path.stat()
    key = (str(path), st.st_size, st.st_mtime_ns)
    if key not in _DIGEST_CACHE:
        h = hashlib.sha256()
        with open(path, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
        _DIGEST_CACHE[key] = h.hexdigest()
    return {"size": st.st_size, "sha256": _DIGEST_CACHE[key]}


def artifact_files(root: Path, name: str) -> dict:
    """Path (relative to ``root``) -> :func:`file_digest` of every file of the artifact ``name``
    (a file, or every file under a folder artifact but temporary ones); empty when it does not exist."""
    path = root / name
    if path.is_file():
        return {name: file_digest(path)}
    if path.is_dir():
        return {p.relative_to(root).as_posix(): file_digest(p) for p in sorted(path.rglob("*"))
                if p.is_file() and not p.name.endswith(TMP_SUFFIX)}
    return {}


def content_digest(files: dict) -> str:
    """One digest of an artifact's :func:`artifact_files` (what its ``inputs`` entries record)."""
    return hashlib.sha256(json.dumps(files, sort_keys=True).encode()).hexdigest()[:16]


def changed_files(root: Path, entry: dict) -> list[str]:
    """The files an entry lists whose size or digest differ now (or that are gone), with what changed."""
    out = []
    for rel, want in entry.get("files", {}).items():
        p = root / rel
        if not p.is_file():
            out.append(f"{rel} is gone")
            continue
        size = p.stat().st_size
        if size != want["size"]:
            out.append(f"{rel} has {size} bytes, {want['size']} when written")
        elif file_digest(p)["sha256"] != want["sha256"]:
            out.append(f"{rel} changed since it was written (SHA-256 differs)")
    return out


def whole_digest(root: Path, name: str) -> str | None:
    """Digest of the artifact ``name`` of the run folder ``root`` when its files are the ones its stage wrote
    (:func:`content_digest`); None when it is not there, not in the manifest, changed, or the manifest is
    damaged."""
    try:
        entry = read(root / MANIFEST_FILE)["artifacts"].get(name)
    except ArtifactError:
        return None
    if entry is None or not (root / name).exists() or changed_files(root, entry):
        return None
    return content_digest(artifact_files(root, name))
