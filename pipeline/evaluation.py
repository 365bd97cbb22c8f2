"""Running the full model of a problem: batches in workers, resumable; the baseline's objectives.

The stages that simulate (simulate, refine, verify, audit) share these; each
batch is one call of :meth:`pipeline.problem.Problem.evaluate` in a worker
process limited to one BLAS thread. Samples are cut into fixed batches of
``batch_size`` designs (by sample id); each batch is stored as soon as it
completes, so a rerun after an interrupt computes only the missing batches and
ends with the same result as an uninterrupted run. With ``backend: dask`` the
batches run on a ``dask.distributed`` cluster through joblib's dask backend.
"""
from __future__ import annotations

import os

import numpy as np

from .problem import objective_names
from .errors import StageError


def simulate_batch(designs, sample_ids, problem, verify=False):
    """One worker call: the problem's full model on a batch of designs -> (details, responses) tables."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1):
        ev = problem.evaluate(np.atleast_2d(np.asarray(designs, dtype=float)), sample_ids, verify=verify)
    return ev.details, ev.responses


def baseline_objectives(problem):
    """The baseline design's full-model objectives, shape (n_obj,), for the hypervolume's reference point
    (:func:`pipeline.moo.reference_from`); a failed baseline is an error that names the remedy."""
    X = problem.space.array(problem.references["baseline"])
    base = simulate_batch(X, [0], problem)[1].iloc[0]
    names = list(objective_names(problem))
    F = base[names].to_numpy(float)
    if not np.all(np.isfinite(F)):
        raise StageError(f"the baseline design failed on the full model ({base['message']}), so the "
                         f"audit.reference_factor rule has no point: set audit.reference_point: [{', '.join(names)}]")
    return F


class LokyRunner:
    """joblib's loky workers, each ending with this process (:func:`pipeline.workers.watch_owner`)."""

    def __init__(self, section):
        self.section = section

    def __enter__(self):
        from joblib import Parallel

        from .workers import watch_owner

        # each worker ends with this process, also on kill -9 (pipeline.workers)
        return Parallel(n_jobs=self.section.n_jobs, backend="loky", return_as="generator", initializer=watch_owner,
                        initargs=(os.getpid(),))

    def __exit__(self, *exc):
        return False


class DaskRunner:
    """joblib over a ``dask.distributed`` cluster (``simulate.backend: dask``)."""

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


def make_batches(samples, batch_size):
    """Fixed batches of consecutive sample ids: list of (batch_id, sample frame)."""
    ids = samples["sample_id"].to_numpy()
    order = np.argsort(ids, kind="stable")
    s = samples.iloc[order]
    return [(b, s.iloc[i:i + batch_size]) for b, i in enumerate(range(0, len(s), batch_size))]


def simulate(samples, section, problem, store, log=None):
    """Run the full model on every sample.

    Parameters
    ----------
    samples : DataFrame
        From the sample stage.
    section : SimulateSection
        ``n_jobs``, ``batch_size``, ``backend``, ``scheduler_address``,
        ``max_failed_share``, ``progress``.
    problem : Problem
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
        _run_missing(batches, store.done(), section, problem, store)
        sims, resp, damaged = store.load([b for b, _ in batches])
        stale = [b for b in _stale_batches(batches, resp, list(problem.space.names)) if b not in damaged]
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
    keys = [c for c in ("sample_id", "condition_id", "orbit_id") if c in sims.columns]  # the details' own keys
    sims = sims.sort_values(keys, kind="stable").reset_index(drop=True)
    resp = resp.sort_values("sample_id", kind="stable").reset_index(drop=True)
    return sims, resp


def _run_missing(batches, done, section, problem, store):
    """Simulate the batches not in ``done`` over the section's workers, saving each as it finishes."""
    from joblib import delayed

    todo = [(b, s) for b, s in batches if b not in done]
    if not todo:
        return
    tasks = (delayed(simulate_batch)(problem.space.array(s), s["sample_id"].to_numpy(), problem) for b, s in todo)
    bar = _progress(section.progress, len(batches), len(batches) - len(todo))
    runner = DaskRunner(section) if section.backend == "dask" else LokyRunner(section)
    with runner as parallel:
        for b, (sims, resp) in zip([b for b, _ in todo], parallel(tasks)):
            store.save(b, sims, resp)
            bar.update(1)
    bar.close()


def _stale_batches(batches, resp, names):
    """Ids of the batches whose checkpointed designs differ from the batch's designs in the sample table."""
    if not len(resp):
        return []
    have = resp.set_index("sample_id")[names]
    have = have[~have.index.duplicated()]
    stale = []
    for b, s in batches:
        want = s.set_index("sample_id")[names].astype(float)
        got = have.reindex(want.index).astype(float)
        if not np.array_equal(got.to_numpy(), want.to_numpy()):  # NaN-free: the input is checked finite
            stale.append(b)
    return stale


def _stderr(line):
    import sys

    print(line, file=sys.stderr, flush=True)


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
