"""Checkpoints of the stages that run the full model (simulate, refine, audit): one pair of Parquet
files per finished batch, so an interrupted stage resumes where it stopped.

A batch that cannot be read (a truncated or deleted file) is set aside
(renamed ``*.damaged``, never deleted) and reported, and the stage computes
it again in the same run; the caller decides (simulate compares each batch's
designs with its input table and sets aside a batch made from other data).
"""
from __future__ import annotations

import shutil

import pandas as pd

from .artifacts import RunFolder, atomic_path, remove_temporary

DAMAGED_SUFFIX = ".damaged"


class BatchStore:
    """Checkpoints of one stage: batch id -> (simulations, responses) tables.

    Batches live under ``<root>/<lineage>-b<batch_size>/`` (``root``
    ``simulate_batches``; the refine stage's rounds: :class:`RoundStores`); a
    change of config (lineage) or batch size starts a fresh folder, so a resume
    never mixes batches of two configs. ``stage`` is named in messages.
    Temporary files of writes a killed run left behind are removed on opening
    (the stage's lock keeps a second writer out).
    """

    def __init__(self, folder: RunFolder, lineage: str, batch_size: int, root: str = "simulate_batches",
                 stage: str = "simulate"):
        root = folder.path / root
        self.stage = stage
        self.dir = root / f"{lineage}-b{batch_size}"
        self.dir.mkdir(parents=True, exist_ok=True)
        remove_temporary(self.dir)
        for other in root.iterdir():
            if other.is_dir() and other != self.dir:
                shutil.rmtree(other, ignore_errors=True)

    def _paths(self, b):
        return self.dir / f"sims_{b:05d}.parquet", self.dir / f"resp_{b:05d}.parquet"

    def done(self) -> set:
        """Ids of the batches whose two files are there (the responses file is written last)."""
        return {b for b in (int(p.stem.split("_")[1]) for p in self.dir.glob("resp_*.parquet"))
                if self._paths(b)[0].exists()}

    def save(self, b, sims: pd.DataFrame, resp: pd.DataFrame):
        ps, pr = self._paths(b)
        with atomic_path(ps) as tmp:
            sims.to_parquet(tmp, index=False)
        with atomic_path(pr) as tmp:
            resp.to_parquet(tmp, index=False)

    def set_aside(self, b) -> list:
        """Rename the files of batch ``b`` to ``*.damaged`` (kept for a look, never read again); their new paths."""
        out = []
        for p in self._paths(b):
            if p.exists():
                p.replace(p.with_name(p.name + DAMAGED_SUFFIX))
                out.append(p.with_name(p.name + DAMAGED_SUFFIX))
        return out

    def load(self, batch_ids):
        """(simulations, responses, damaged): the tables of the readable batches, concatenated, and the ids of
        those that could not be read (set aside: :meth:`set_aside`)."""
        sims, resp, damaged = [], [], []
        for b in batch_ids:
            ps, pr = self._paths(b)
            try:
                s, r = pd.read_parquet(ps), pd.read_parquet(pr)
            except Exception:  # pyarrow raises many types on a damaged file; OSError on a missing one
                self.set_aside(b)
                damaged.append(b)
                continue
            sims.append(s)
            resp.append(r)
        concat = lambda frames: pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
        return concat(sims), concat(resp), damaged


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
