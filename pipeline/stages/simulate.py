"""The simulate stage: the problem's full model over every sample, in parallel (joblib), resumable.

The batches, workers and checkpoints are :func:`pipeline.evaluation.simulate`'s;
this stage checks the sample table first and the share of failed designs after.
"""
from __future__ import annotations


import numpy as np
import pandas as pd

from ..evaluation import simulate
from . import StageError


def check_samples(samples, space, name="samples.parquet"):
    """Raise StageError naming the first row of ``samples`` that is not a design of the design space.

    A design must be finite and inside the bounds (integer variables integral), and sample ids distinct
    integers. The model itself never sees such a row: a non-finite or out-of-bounds design is a damaged
    or hand-edited table, not a design to report as failed.
    """
    remedy = "rerun `isu sample --config CONFIG` to draw the samples again"
    missing = [c for c in ("sample_id", *space.names) if c not in samples.columns]
    if missing:
        raise StageError(f"simulate: {name} lacks columns {missing}: {remedy}")
    ids = samples["sample_id"].to_numpy()
    if not np.issubdtype(ids.dtype, np.integer) or len(np.unique(ids)) != len(ids):
        raise StageError(f"simulate: {name} column sample_id must hold distinct integers: {remedy}")
    for j, key in enumerate(space.names):
        x = pd.to_numeric(samples[key], errors="coerce").to_numpy(dtype=float)
        lo, hi, integer = space.lower[j], space.upper[j], bool(space.integer[j])
        bad = ~(np.isfinite(x) & (x >= lo) & (x <= hi))
        if integer:
            bad |= np.isfinite(x) & (x != np.round(x))
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            allowed = f"design_space.{key} = [{lo:g}, {hi:g}]" + (", an integer" if integer else "")
            why = "is not finite" if not np.isfinite(x[row]) else f"is not in {allowed}"
            raise StageError(f"simulate: {name} row {row} (sample_id {ids[row]}): {key}={samples[key].iloc[row]} "
                             f"{why} ({int(bad.sum())} such row(s) in all): {remedy}")


def check_failures(responses, section):
    """Raise StageError when more than ``max_failed_share`` of the designs failed.

    The message counts the failed designs by ``reason`` (the three most
    common), each with one of its messages as an example.
    """
    failed = (responses["status"] != "ok").mean() if len(responses) else 0.0
    if failed > section.max_failed_share:
        bad = responses.loc[responses["status"] != "ok"]
        top = bad.groupby("reason", sort=False)["message"].agg(count="size", example="first")
        top = top.sort_values("count", ascending=False, kind="stable").head(3)
        raise StageError(f"{failed:.0%} of the designs failed (simulate.max_failed_share = "
                         f"{section.max_failed_share:g}); most common: " +
                         "; ".join(f"{row['count']} x {reason} (e.g. {row['example']})" for reason, row in top.iterrows()))


def run(inputs, section, problem, store):
    """Stage adapter (:mod:`pipeline.graph`): ``samples.parquet`` -> ``simulations.parquet``, ``responses.parquet``.

    Raises StageError when more than ``section.max_failed_share`` of the
    designs failed; the runner then writes no output (the finished batches
    stay in ``store``).
    """
    samples = inputs["samples.parquet"]
    check_samples(samples, problem.space)
    sims, resp = simulate(samples, section, problem, store)
    check_failures(resp, section)
    return {"simulations.parquet": sims, "responses.parquet": resp}
