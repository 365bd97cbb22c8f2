"""Replicates: the study on several sample seeds, each in its own run folder, and the spread of its answer.

A recommendation that holds for one sample seed only is luck. ``isu
replicates --config FILE`` (``make replicates``; not in ``make all``) runs the
study's stages up to verify (:data:`STAGES`) with ``sample.seed`` set to each
of ``replicates.seeds``, in run folders ``<run.name>-seed<k>`` beside the
config's own (the config's own seed in its own folder; each resumable and
skipped when up to date, like ``isu run``),
and writes, in the config's run folder, ``replicates.csv`` (one row per seed:
refine's status, the recommendation and its full-model f1 / f2 as the verify
stage reran it, the metamodels' last proposal and its errors, the designs run
and the verified front's hypervolume) and ``replicates.md``, the report's
section: the table and the spread over the seeds.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from . import graph
from .artifacts import RunFolder, atomic_path
from .config import load_config
from .model.parameters import DESIGN_VARIABLES
from .model.study import DESIGN_COLUMNS, OBJECTIVES
from .moo import hypervolume, pipeline_designs, verified_front
from .runner import run_all

OBJ = tuple(o.name for o in OBJECTIVES)
#: The stages each replicate runs: what the recommendation and its verification depend on.
STAGES = graph.upstream("verify")
#: Figures of the spread over the seeds.
SPREAD_COLUMNS = (*OBJ, "hypervolume")


def seed_config(path, overrides, seed):
    """The config of the replicate with sample seed ``seed``: run folder ``<run.name>-seed<seed>``, or the
    config's own run folder when ``seed`` is its own ``sample.seed`` (``make all``'s run is that replicate)."""
    base = load_config(path, overrides)
    if int(seed) == base.sample.seed:
        return base
    return load_config(path, [*overrides, f"sample.seed={int(seed)}", f"run.name={base.run.name}-seed{int(seed)}"])


def summary_row(folder: RunFolder, seed, reference_hv=None):
    """One replicate's row of ``replicates.csv`` from its run folder's artifacts."""
    responses, infill = folder.read("responses.parquet"), folder.read("infill.parquet")
    ver, opt = folder.read("verification.csv"), folder.read("optimum.json")
    hist = folder.read("refine_history.csv")
    rec = ver[ver["role"] == "optimum"].iloc[0]
    designs = pipeline_designs(responses, ver, DESIGN_COLUMNS, infill)
    F = designs[list(OBJ)].to_numpy(float)[verified_front(designs, OBJ, DESIGN_VARIABLES)]
    ref = np.array([opt["refine"]["reference_point"][o] for o in OBJ], float)
    hv = hypervolume(F, ref)
    prop = opt.get("proposal") or {}
    verified = prop.get("verified") or {}
    row = {"seed": int(seed), "run": folder.path.name, "refine_status": opt["refine"]["status"],
           "rounds": int(len(hist)), "refuted_proposals": int(hist["refuted"].sum()) if len(hist) else 0,
           **{v: rec[v] for v in DESIGN_VARIABLES},
           **{o: float(rec[o]) for o in OBJ},
           **{f"{o}_stated": float(opt[o]) for o in OBJ},
           "feasible": bool(rec["feasible"]),
           "decision_set": len((opt.get("recommendation") or {}).get("decision_set", [])),
           **{f"proposal_{o}_pred": prop.get(f"{o}_pred") for o in OBJ},
           **{f"proposal_{o}": verified.get(o) for o in OBJ},
           "designs": int(opt["refine"]["designs"]["total_distinct"]), "hypervolume": hv,
           "hypervolume_share": hv / reference_hv if reference_hv else np.nan}
    return row


def spread(table):
    """Mean, standard deviation (sample), minimum and maximum over the seeds of :data:`SPREAD_COLUMNS`."""
    cols = [c for c in SPREAD_COLUMNS if c in table]
    return pd.DataFrame({"statistic": ["mean", "std", "min", "max"],
                         **{c: [table[c].mean(), table[c].std(ddof=1) if len(table) > 1 else 0.0, table[c].min(),
                                table[c].max()] for c in cols}})


def markdown(table, stats, section, n_designs_limit=None):
    """``replicates.md``: the report's section on the seeds."""
    def md(df):
        head = "| " + " | ".join(map(str, df.columns)) + " |"
        rule = "|" + "---|" * len(df.columns)
        body = ["| " + " | ".join(f"{v:.5g}" if isinstance(v, float) else str(v) for v in r) + " |"
                for r in df.itertuples(index=False)]
        return "\n".join([head, rule, *body])

    show = table[["seed", "refine_status", "rounds", "refuted_proposals", *DESIGN_VARIABLES, *OBJ, "decision_set",
                  "designs", "hypervolume", "hypervolume_share"]].copy()
    for v in ("Dz", "Dd"):
        show[v] = show[v] * 1e3
    show = show.rename(columns={"Dz": "Dz [mm]", "Dd": "Dd [mm]"})
    lines = ["## Replicates: the study on other sample seeds", "",
             f"The study's stages up to verify with sample.seed in {section.seeds}, each in its own run folder. "
             "f1 and f2 are the recommendation's full-model values as the verify stage reran them; the "
             "hypervolume is that of the verified front of every design the run simulated, on the reference point "
             "of the audit section's rule" + (f", and its share of the best known {section.reference_hypervolume:g}"
                                             if section.reference_hypervolume else "") + ".", "", md(show), "",
             "Spread over the seeds:", "", md(stats), ""]
    converged = int((table["refine_status"] == "converged").sum())
    lines.append(f"Refine converged on {converged} of {len(table)} seeds; the largest difference between a "
                 "recommendation's stated and rerun values is "
                 f"{max(float(np.max(np.abs(table[f'{o}_stated'] / table[o] - 1))) for o in OBJ):.2e} (relative).")
    return "\n".join(lines) + "\n"


def replicates(path, overrides=(), log=print):
    """Run every replicate (resumable), then write ``replicates.csv`` and ``replicates.md``; returns the table."""
    base = load_config(path, overrides)
    section = base.replicates
    rows = []
    for seed in section.seeds:
        cfg = seed_config(path, overrides, seed)
        log(f"[replicates] seed {seed}: run folder {cfg.run.data_dir}/{cfg.run.name}")
        folder = run_all(cfg, log=log, stages=STAGES)
        rows.append(summary_row(folder, seed, section.reference_hypervolume))
    table = pd.DataFrame(rows)
    stats = spread(table)
    out = RunFolder(base).path
    out.mkdir(parents=True, exist_ok=True)
    with atomic_path(out / "replicates.csv") as tmp:
        table.to_csv(tmp, index=False)
    with atomic_path(out / "replicates.md") as tmp:
        tmp.write_text(markdown(table, stats, section))
    return table
