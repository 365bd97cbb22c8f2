"""The simulate stage: the full model over every sample x condition, in parallel (joblib).

Samples are cut into fixed batches of ``batch_size`` designs (by sample id);
each batch is one worker call of the compiled batch simulator and is stored as
soon as it completes, so a rerun after an interrupt computes only the missing
batches and ends with the same result as an uninterrupted run. With
``backend: dask`` the batches run on a ``dask.distributed`` cluster through
joblib's dask backend.
"""
from __future__ import annotations

import os

import numpy as np
import pandas as pd

from ..model.parameters import DESIGN_VARIABLES
from ..model.study import evaluate_designs
from ..study_tables import study_frames
from . import StageError


def simulate_batch(designs, sample_ids, ctx):
    """One worker call: the study's conditions for a batch of designs."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1):
        result = evaluate_designs(designs, ctx.study, ctx.params, eos=ctx.eos, ride_settings=ctx.ride)
    return study_frames(result, ctx, sample_ids)


def baseline_objectives(ctx):
    """The baseline design's (Table A1) full-model objectives, shape (n_obj,), for the hypervolume's reference
    point (:func:`pipeline.moo.reference_from`); a failed baseline is an error that names the remedy."""
    from ..model.parameters import BASELINE_DESIGN
    from ..model.study import OBJECTIVES

    base = simulate_batch(np.array([[float(BASELINE_DESIGN[k]) for k in DESIGN_VARIABLES]]), [0], ctx)[1].iloc[0]
    F = base[[o.name for o in OBJECTIVES]].to_numpy(float)
    if not np.all(np.isfinite(F)):
        raise StageError(f"the baseline design failed on the full model ({base['message']}), so the "
                         "audit.reference_factor rule has no point: set audit.reference_point: [f1, f2]")
    return F


def make_batches(samples, batch_size):
    """Fixed batches of consecutive sample ids: list of (batch_id, sample frame)."""
    ids = samples["sample_id"].to_numpy()
    order = np.argsort(ids, kind="stable")
    s = samples.iloc[order]
    return [(b, s.iloc[i:i + batch_size]) for b, i in enumerate(range(0, len(s), batch_size))]


def simulate(samples, section, ctx, store, log=None):
    """Run the full model on every sample.

    Parameters
    ----------
    samples : DataFrame
        From the sample stage.
    section : SimulateSection
        ``n_jobs``, ``batch_size``, ``backend``, ``scheduler_address``,
        ``max_failed_share``, ``progress``.
    ctx : ModelContext
    store : object
        Checkpoint store with ``done() -> set[int]``, ``save(batch_id, sims,
        responses)``, ``load(batch_ids) -> (sims, responses, damaged ids)``
        and ``set_aside(batch_id)``.
    log : callable, optional
        Gets one line per checkpoint set aside (default: stderr).

    Returns
    -------
    (simulations, responses) : DataFrames

    A checkpoint that cannot be read, or whose designs are not its batch's
    designs in ``samples`` (the table changed since it was computed), is set
    aside and its batch computed again, once.
    """
    batches = make_batches(samples, section.batch_size)
    for attempt in range(2):
        _run_missing(batches, store.done(), section, ctx, store)
        sims, resp, damaged = store.load([b for b, _ in batches])
        stale = [b for b in _stale_batches(batches, resp) if b not in damaged]
        for b in stale:
            store.set_aside(b)
        if not damaged and not stale:
            break
        if attempt:
            raise StageError(f"simulate: checkpoints {sorted(damaged + stale)} are unreadable or do not match their "
                             "designs twice in a row; check the disk holding the run folder")
        what = [f"{len(ids)} {kind} {sorted(ids)}" for ids, kind in ((damaged, "unreadable"), (stale, "made from other "
                "designs than the sample table's")) if ids]
        (log or _stderr)(f"simulate: checkpoints set aside (renamed *.damaged), computed again: {'; '.join(what)}")
    sims = sims.sort_values(["sample_id", "condition_id", "orbit_id"], kind="stable").reset_index(drop=True)
    resp = resp.sort_values("sample_id", kind="stable").reset_index(drop=True)
    return sims, resp


def _run_missing(batches, done, section, ctx, store):
    """Simulate the batches not in ``done`` over the section's workers, saving each as it finishes."""
    from joblib import delayed

    todo = [(b, s) for b, s in batches if b not in done]
    if not todo:
        return
    tasks = (delayed(simulate_batch)(s[list(DESIGN_VARIABLES)].to_numpy(float), s["sample_id"].to_numpy(), ctx)
             for b, s in todo)
    bar = _progress(section.progress, len(batches), len(batches) - len(todo))
    runner = _dask_runner(section) if section.backend == "dask" else _loky_runner(section)
    with runner as parallel:
        for b, (sims, resp) in zip([b for b, _ in todo], parallel(tasks)):
            store.save(b, sims, resp)
            bar.update(1)
    bar.close()


def _stale_batches(batches, resp):
    """Ids of the batches whose checkpointed designs differ from the batch's designs in the sample table."""
    if not len(resp):
        return []
    have = resp.set_index("sample_id")[list(DESIGN_VARIABLES)]
    have = have[~have.index.duplicated()]
    stale = []
    for b, s in batches:
        want = s.set_index("sample_id")[list(DESIGN_VARIABLES)].astype(float)
        got = have.reindex(want.index).astype(float)
        if not np.array_equal(got.to_numpy(), want.to_numpy()):  # NaN-free: the input is checked finite
            stale.append(b)
    return stale


def _stderr(line):
    import sys

    print(line, file=sys.stderr, flush=True)


def check_samples(samples, lower, upper, name="samples.parquet"):
    """Raise StageError naming the first row of ``samples`` that is not a design of the design space.

    A design must be finite and inside the bounds (``design_space``; ``n`` an integer), and sample ids
    distinct integers. The model itself never sees such a row: a non-finite or out-of-bounds design is
    a damaged or hand-edited table, not a design to report as failed.
    """
    remedy = "rerun `isu sample --config CONFIG` to draw the samples again"
    missing = [c for c in ("sample_id", *DESIGN_VARIABLES) if c not in samples.columns]
    if missing:
        raise StageError(f"simulate: {name} lacks columns {missing}: {remedy}")
    ids = samples["sample_id"].to_numpy()
    if not np.issubdtype(ids.dtype, np.integer) or len(np.unique(ids)) != len(ids):
        raise StageError(f"simulate: {name} column sample_id must hold distinct integers: {remedy}")
    for j, key in enumerate(DESIGN_VARIABLES):
        x = pd.to_numeric(samples[key], errors="coerce").to_numpy(dtype=float)
        bad = ~(np.isfinite(x) & (x >= lower[j]) & (x <= upper[j]))
        if key == "n":
            bad |= np.isfinite(x) & (x != np.round(x))
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            allowed = f"design_space.{key} = [{lower[j]:g}, {upper[j]:g}]" + (", an integer" if key == "n" else "")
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


class _loky_runner:
    def __init__(self, section):
        self.section = section

    def __enter__(self):
        from joblib import Parallel

        from ..workers import watch_owner

        # each worker ends with this process, also on kill -9 (pipeline.workers)
        return Parallel(n_jobs=self.section.n_jobs, backend="loky", return_as="generator", initializer=watch_owner,
                        initargs=(os.getpid(),))

    def __exit__(self, *exc):
        return False


class _dask_runner:
    def __init__(self, section):
        self.section = section

    def __enter__(self):
        try:
            from dask.distributed import Client
        except ImportError:
            raise StageError("simulate.backend 'dask' needs dask.distributed: pip install '.[cluster]'") from None
        from joblib import Parallel, parallel_config

        try:
            self.client = Client(self.section.scheduler_address, timeout=30)
        except OSError as e:
            raise StageError(f"simulate.scheduler_address={self.section.scheduler_address!r}: cannot connect ({e})") from None
        self.cfg = parallel_config(backend="dask")
        self.cfg.__enter__()
        return Parallel(return_as="generator")

    def __exit__(self, *exc):
        self.cfg.__exit__(*exc)
        self.client.close()
        return False


class _NoBar:
    def update(self, k):
        pass

    def close(self):
        pass


def _progress(enabled, total, initial):
    if not enabled:
        return _NoBar()
    from tqdm import tqdm

    # disable=None: a bar on a terminal only, not in logs or CI output
    return tqdm(total=total, initial=initial, desc="simulate (batches)", unit="batch", leave=False, disable=None)


def run(inputs, section, ctx, store):
    """Stage adapter (:mod:`pipeline.graph`): ``samples.parquet`` -> ``simulations.parquet``, ``responses.parquet``.

    Raises StageError when more than ``section.max_failed_share`` of the
    designs failed; the runner then writes no output (the finished batches
    stay in ``store``).
    """
    samples = inputs["samples.parquet"]
    check_samples(samples, ctx.lower, ctx.upper)
    sims, resp = simulate(samples, section, ctx, store)
    check_failures(resp, section)
    return {"simulations.parquet": sims, "responses.parquet": resp}
