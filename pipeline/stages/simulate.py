"""Stage 2: the full model over every sample x condition, in parallel (joblib).

Samples are cut into fixed batches of ``batch_size`` designs (by sample id);
each batch is one worker call of the compiled batch simulator and is stored as
soon as it completes, so a rerun after an interrupt computes only the missing
batches and ends with the same result as an uninterrupted run. With
``backend: dask`` the batches run on a ``dask.distributed`` cluster through
joblib's dask backend.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from ..model.parameters import DESIGN_VARIABLES
from ..model.ride import RESULT_FIELDS
from ..model.study import evaluate_designs
from . import StageError

SIM_COLUMNS = ["sample_id", "condition_id", "temperature_C", "frequency_Hz", "amplitude_m", "status", "status_code",
               "reason", "message", *RESULT_FIELDS, "orbit_periods", "settle_time", "method"]


def study_frames(result, ctx, sample_ids):
    """Per-simulation and per-design tables of a :class:`StudyResult`.

    Returns
    -------
    sims : DataFrame
        One row per design x condition (:data:`SIM_COLUMNS`); ``status_code``
        (int64) and ``reason`` (its name, "" when ok) say why a run failed.
    responses : DataFrame
        One row per design: design, L2, status, reason (the first failed
        condition's, "" when ok), message, f1, f2, max_rms, the
        per-condition RMS (``rms_T20_f1`` ...), feasible, stop_contact (rides a
        travel stop in some condition), n_failed.
    """
    n, nc = len(result.designs), len(result.conditions)
    r = result.rides
    sims = pd.DataFrame({
        "sample_id": np.repeat(np.asarray(sample_ids, dtype=np.int64), nc),
        "condition_id": np.tile(np.arange(nc, dtype=np.int64), n),
        "temperature_C": np.tile([c.temperature_C for c in result.conditions], n),
        "frequency_Hz": np.tile([c.frequency_Hz for c in result.conditions], n),
        "amplitude_m": np.tile([c.amplitude_m for c in result.conditions], n),
        "status": r.status.astype(str),
        "status_code": r.status_code.astype(np.int64),
        "reason": r.reason.astype(str),
        "message": r.message.astype(str),
        **{name: getattr(r, name) for name in RESULT_FIELDS},
        "orbit_periods": r.orbit_periods.astype(np.int64),
        "settle_time": r.settle_time,
        "method": r.method.astype(str),
    })
    resp = pd.DataFrame(result.designs, columns=list(DESIGN_VARIABLES))
    resp["n"] = resp["n"].round().astype(np.int64)
    resp.insert(0, "sample_id", np.asarray(sample_ids, dtype=np.int64))
    resp["L2"] = result.L2
    resp["status"] = result.status.astype(str)
    resp["reason"] = result.reason.astype(str)
    resp["message"] = result.message.astype(str)
    resp["f1"] = result.f1
    resp["f2"] = result.f2
    resp["max_rms"] = result.max_rms
    for j, label in enumerate(ctx.condition_labels()):
        resp[label] = result.rms[:, j]
    resp["feasible"] = result.feasible.astype(bool)
    # The regime a metamodel may need: the design rides a travel stop in some condition.
    resp["stop_contact"] = (np.nan_to_num(r.stop_penetration.reshape(n, nc)) > 0).any(axis=1)
    resp["n_failed"] = (r.status.reshape(n, nc) != "ok").sum(axis=1).astype(np.int64)
    return sims, resp


def simulate_batch(designs, sample_ids, ctx):
    """One worker call: the study's conditions for a batch of designs."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1):
        result = evaluate_designs(designs, ctx.study, ctx.params, eos=ctx.eos, ride_settings=ctx.ride)
    return study_frames(result, ctx, sample_ids)


def make_batches(samples, batch_size):
    """Fixed batches of consecutive sample ids: list of (batch_id, sample frame)."""
    ids = samples["sample_id"].to_numpy()
    order = np.argsort(ids, kind="stable")
    s = samples.iloc[order]
    return [(b, s.iloc[i:i + batch_size]) for b, i in enumerate(range(0, len(s), batch_size))]


def simulate(samples, section, ctx, store):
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
        responses)`` and ``load(batch_ids) -> (sims, responses)``.

    Returns
    -------
    (simulations, responses) : DataFrames
    """
    from joblib import Parallel, delayed, parallel_config

    batches = make_batches(samples, section.batch_size)
    done = store.done()
    todo = [(b, s) for b, s in batches if b not in done]
    if todo:
        tasks = (delayed(simulate_batch)(s[list(DESIGN_VARIABLES)].to_numpy(float), s["sample_id"].to_numpy(), ctx)
                 for b, s in todo)
        ids = [b for b, _ in todo]
        bar = _progress(section.progress, len(batches), len(batches) - len(todo))
        if section.backend == "dask":
            runner = _dask_runner(section)
        else:
            runner = _loky_runner(section)
        with runner as parallel:
            for b, (sims, resp) in zip(ids, parallel(tasks)):
                store.save(b, sims, resp)
                bar.update(1)
        bar.close()
    sims, resp = store.load([b for b, _ in batches])
    sims = sims.sort_values(["sample_id", "condition_id"], kind="stable").reset_index(drop=True)
    resp = resp.sort_values("sample_id", kind="stable").reset_index(drop=True)
    return sims, resp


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

        return Parallel(n_jobs=self.section.n_jobs, backend="loky", return_as="generator")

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
    missing = [c for c in ("sample_id", *DESIGN_VARIABLES) if c not in samples.columns]
    if missing:
        raise StageError(f"simulate: samples.parquet lacks columns {missing}; rerun the sample stage")
    sims, resp = simulate(samples, section, ctx, store)
    check_failures(resp, section)
    return {"simulations.parquet": sims, "responses.parquet": resp}
