"""Speed of the compiled batch ride model against a plain solve_ivp loop.

Runs the study's nine conditions for N designs (default 380, the paper's
sample) with the project's simulator, in parallel over the machine's cores as
the simulate stage does, and, in the same process, a plain
``scipy.integrate.solve_ivp`` (RK45, rtol 1e-6) per-simulation loop on a
subset of the same simulations. Prints simulations per second, wall times,
their ratio and the largest RMS difference between the two.

    .venv/bin/python benchmarks/simulate.py [--designs 380] [--subset 3] [--jobs 2]
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", type=int, default=380)
    ap.add_argument("--subset", type=int, default=3, help="designs (x 9 conditions) for the solve_ivp loop")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--config", default="configs/paper.yaml")
    args = ap.parse_args()

    from joblib import Parallel, delayed

    from pipeline.config import ModelContext, load_config
    from pipeline.model.ride_scipy import simulate_scipy
    from pipeline.model.study import evaluate_designs
    from pipeline.stages.sample import sample
    from pipeline.stages.simulate import make_batches, simulate_batch

    cfg = load_config(args.config, overrides=[f"sample.n_samples={args.designs}"])
    ctx = ModelContext(cfg)
    samples = sample(cfg.sample, ctx.lower, ctx.upper, ctx.params)
    X = samples[["L1", "L3", "Dz", "Dd", "n"]].to_numpy(float)
    nc = len(ctx.study.conditions)
    n_sims = len(X) * nc

    # Warm up: compile (or load the cached) kernel in this process and the workers.
    evaluate_designs(X[:1], ctx.study, ctx.params, eos=ctx.eos, ride_settings=ctx.ride)
    Parallel(n_jobs=args.jobs)(delayed(simulate_batch)(X[i:i + 1], [i], ctx) for i in range(args.jobs))

    t0 = time.perf_counter()
    batches = make_batches(samples, cfg.simulate.batch_size)
    parts = Parallel(n_jobs=args.jobs)(
        delayed(simulate_batch)(s[["L1", "L3", "Dz", "Dd", "n"]].to_numpy(float), s["sample_id"].to_numpy(), ctx)
        for _, s in batches)
    t_par = time.perf_counter() - t0
    sims = np.concatenate([p[0]["rms_acceleration"].to_numpy() for p in parts])
    status = np.concatenate([p[0]["status"].to_numpy() for p in parts])
    reason, count = np.unique(np.concatenate([p[0]["reason"].to_numpy() for p in parts])[status != "ok"],
                              return_counts=True)
    by_reason = "".join(f", {c} {r}" for r, c in zip(reason, count))

    t0 = time.perf_counter()
    sub = X[:args.subset]
    ours_sub = evaluate_designs(sub, ctx.study, ctx.params, eos=ctx.eos, ride_settings=ctx.ride)
    t_ours_sub = time.perf_counter() - t0

    t0 = time.perf_counter()
    ref = []
    calls = 0
    for d in sub:
        for c in ctx.study.conditions:
            r = simulate_scipy(d, c.temperature_C, c.frequency_Hz, c.amplitude_m, ctx.params, eos=ctx.eos,
                               rtol=1e-6, atol=1e-9, method="RK45")
            ref.append(r["rms_acceleration"])
            calls += r["rhs_calls"]
    t_ref = time.perf_counter() - t0
    ref = np.array(ref)
    ours = ours_sub.rides.rms_acceleration
    both = np.isfinite(ref) & np.isfinite(ours)
    rel = np.abs(ours[both] / ref[both] - 1.0)

    n_sub = len(ref)
    print(f"designs x conditions      : {len(X)} x {nc} = {n_sims} simulations ({(status != 'ok').sum()} failed{by_reason})")
    print(f"compiled batch, {args.jobs} jobs    : {t_par:8.2f} s wall, {n_sims / t_par:8.1f} simulations/s")
    print(f"compiled batch, 1 process : {t_ours_sub:8.2f} s for the {n_sub}-simulation subset, "
          f"{n_sub / t_ours_sub:8.1f} simulations/s")
    print(f"solve_ivp RK45 rtol 1e-6  : {t_ref:8.2f} s for the same subset, {n_sub / t_ref:8.2f} simulations/s "
          f"({calls} rhs calls; {int((~np.isfinite(ref)).sum())} not periodic within 400 periods)")
    print(f"speed-up, 1 process       : {t_ref / t_ours_sub:8.1f} x   (per-simulation loop / compiled batch)")
    print(f"projected solve_ivp loop  : {t_ref / n_sub * n_sims:8.0f} s for all {n_sims} simulations, "
          f"{t_ref / n_sub * n_sims / t_par:.0f} x the parallel compiled run")
    if rel.size:
        print(f"largest RMS difference    : {rel.max():.2e} relative ({rel.size} simulations compared)")


if __name__ == "__main__":
    main()
