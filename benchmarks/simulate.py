"""Speed of the simulate work in both readings, against a plain solve_ivp loop.

Runs the study's nine conditions for N designs (default 380, the paper's
sample) with the project's simulator, in batches of ``simulate.batch_size``
designs over ``--jobs`` worker processes as the simulate stage does, once per
reading: ``from_rest`` (one simulation per condition) and ``worst`` (the grid
of starts of each condition, 15 by default, grouped into orbits). Prints wall
and CPU times, the starts that never became periodic and the share of the
worst reading's work they take (re-run alone), how many designs have more
than one steady state, the from_rest work again with the exact linkage law at
every stage (``law_table`` off: the baseline of the spline tables), and, in this process, a plain ``scipy.integrate.solve_ivp``
(RK45, rtol 1e-6) loop on a subset of the same simulations from rest: the
per-process ratio and the largest RMS difference.

The numerical settings are RideSettings' defaults (``--ride config``: the
config's ``model.ride`` section instead).

    .venv/bin/python benchmarks/simulate.py [--designs 380] [--subset 3] [--jobs 2] [--ride defaults|config]
"""
from __future__ import annotations

import argparse
import collections
import copy
import dataclasses
import os
import time

import numpy as np

DEEP_PENETRATION = 0.04  # An orbit past a stop by more than this [m] "bounces between the stops" (MODEL.md 6).


def run_batch(X, study, params, eos, ride_settings):
    """One worker call: the study for a batch of designs, with this process's CPU time."""
    from threadpoolctl import threadpool_limits

    from pipeline.model.study import evaluate_designs

    t0 = time.process_time()
    with threadpool_limits(1):
        r = evaluate_designs(X, study, params, eos=eos, ride_settings=ride_settings)
    return {"cpu": time.process_time() - t0, "f1": r.f1, "rms": r.rides.rms_acceleration,
            "status": r.rides.status, "reason": r.rides.reason, "n_orbits": r.n_orbits, "orbits": r.orbits,
            "starts": r.starts, "worst_differs": r.worst_differs, "n_failed_starts": r.n_failed_starts}


def run_mode(X, ctx, orbit, batch_size, jobs):
    """Both readings' simulate work over the worker pool: (wall [s], list of batch results)."""
    from joblib import Parallel, delayed

    study = dataclasses.replace(ctx.study, orbit=orbit)
    t0 = time.perf_counter()
    parts = Parallel(n_jobs=jobs)(delayed(run_batch)(X[b:b + batch_size], study, ctx.params, ctx.eos, ctx.ride)
                                  for b in range(0, len(X), batch_size))
    return time.perf_counter() - t0, parts


def nonperiodic_rerun(X, ctx, parts, batch_size):
    """CPU time [s] of the worst reading's non-periodic starts run alone (one process) and their count."""
    from pipeline.model import ride

    rows, y0, cap = [], [], []
    conds = ctx.study.conditions
    for b, p in enumerate(parts):
        s = p["starts"]
        sel = np.flatnonzero(s.method == "non_periodic")
        for i in sel:
            rows.append((b * batch_size + s.design[i], s.condition[i]))
            y0.append((-s.w0[i], s.v0[i]))
            cap.append(ctx.ride.max_time if (s.w0[i] == 0 and s.v0[i] == 0) else ctx.ride.start_max_time)
    if not rows:
        return 0.0, 0
    d = np.array([X[i] for i, _ in rows])
    c = [conds[j] for _, j in rows]
    cases = ride.build_cases(*d.T, [x.temperature_C for x in c], [x.frequency_Hz for x in c],
                             [x.amplitude_m for x in c], ctx.params, eos=ctx.eos, law_table=ctx.ride.law_table)
    t0 = time.process_time()
    ride.steady_states(cases, ctx.ride, y0=np.array(y0), max_time=np.array(cap))
    return time.process_time() - t0, len(rows)


def scipy_subset(X, ctx, subset):
    """solve_ivp loop and the compiled simulator (from rest, one process) on the first ``subset`` designs."""
    from pipeline.model.ride_scipy import simulate_scipy
    from pipeline.model.study import evaluate_designs

    sub = X[:subset]
    study = dataclasses.replace(ctx.study, orbit="from_rest")
    t0 = time.process_time()
    ours = evaluate_designs(sub, study, ctx.params, eos=ctx.eos, ride_settings=ctx.ride).rides.rms_acceleration
    t_ours = time.process_time() - t0
    t0 = time.process_time()
    ref, calls = [], 0
    for d in sub:
        for c in ctx.study.conditions:
            r = simulate_scipy(d, c.temperature_C, c.frequency_Hz, c.amplitude_m, ctx.params, eos=ctx.eos,
                               rtol=1e-6, atol=1e-9, method="RK45")
            ref.append(r["rms_acceleration"])
            calls += r["rhs_calls"]
    return t_ours, time.process_time() - t0, ours, np.array(ref), calls


def report_mode(name, wall, parts, n_sims, jobs):
    cpu = sum(p["cpu"] for p in parts)
    status = np.concatenate([p["status"] for p in parts])
    reason, count = np.unique(np.concatenate([p["reason"] for p in parts])[status != "ok"], return_counts=True)
    failed = "".join(f", {c} {r}" for r, c in zip(reason, count))
    print(f"{name:9s}: {n_sims:6d} simulations, {wall:7.2f} s wall on {jobs} jobs, {cpu:7.1f} s CPU "
          f"({n_sims / cpu:7.1f} simulations per CPU-second; {(status != 'ok').sum()} conditions failed{failed})")
    return cpu


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", type=int, default=380)
    ap.add_argument("--subset", type=int, default=3, help="designs (x 9 conditions) for the solve_ivp loop")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--config", default="configs/paper.yaml")
    ap.add_argument("--ride", choices=("defaults", "config"), default="defaults",
                    help="numerical settings: RideSettings' defaults or the config's model.ride")
    args = ap.parse_args()

    from joblib import Parallel, delayed

    from pipeline.config import load_config
    from pipeline.model import RideSettings
    from pipeline.problems import problem_of
    from pipeline.stages.sample import sample

    cfg = load_config(args.config, overrides=[f"sample.n_samples={args.designs}"])
    ctx = problem_of(cfg)
    if args.ride == "defaults":
        ctx.ride = RideSettings()
    X = sample(cfg.sample, ctx)[["L1", "L3", "Dz", "Dd", "n"]].to_numpy(float)
    nc, bs = len(ctx.study.conditions), cfg.simulate.batch_size
    n_starts = len(ctx.ride.start_travel) * len(ctx.ride.start_velocity)

    # Warm up: load the cached kernel in this process and the workers.
    quick = dataclasses.replace(ctx.ride, max_time=2.0, start_max_time=2.0)
    run_batch(X[:1], ctx.study, ctx.params, ctx.eos, quick)
    Parallel(n_jobs=args.jobs)(delayed(run_batch)(X[i:i + 1], ctx.study, ctx.params, ctx.eos, quick)
                               for i in range(args.jobs))

    wall_rest, rest = run_mode(X, ctx, "from_rest", bs, args.jobs)
    exact = copy.copy(ctx)
    exact.ride = dataclasses.replace(ctx.ride, law_table=False)
    wall_exact, rest_exact = run_mode(X, exact, "from_rest", bs, args.jobs)
    wall_worst, worst = run_mode(X, ctx, "worst", bs, args.jobs)
    r = ctx.ride
    print(f"designs x conditions: {len(X)} x {nc}; {n_starts} starts per condition in the worst reading; "
          f"batches of {bs} designs; ride settings ({args.ride}): step {r.max_step * 1e3:g} ms, at least "
          f"{r.min_steps_per_period} per period, {r.contact_step * 1e3:g} ms on the stops, window {r.window_orbits} "
          f"orbits, early assignment {'on' if r.early_assignment else 'off'}")
    cpu_rest = report_mode("from_rest", wall_rest, rest, len(X) * nc, args.jobs)
    cpu_worst = report_mode("worst", wall_worst, worst, len(X) * nc * n_starts, args.jobs)
    cpu_exact = sum(p["cpu"] for p in rest_exact)
    diff = np.abs(np.concatenate([p["rms"] for p in rest]) / np.concatenate([p["rms"] for p in rest_exact]) - 1.0)
    print(f"from_rest with the exact linkage law at every stage (ride law_table off): {wall_exact:7.2f} s wall, "
          f"{cpu_exact:7.1f} s CPU; the tables take {1.0 - cpu_rest / cpu_exact:.0%} off the CPU time "
          f"(ratio {cpu_exact / cpu_rest:.2f} x); RMS the same to 1e-6 in {(diff <= 1e-6).mean():.1%} of the "
          f"conditions (median difference {np.nanmedian(diff):.1e}; the others are chaotic or on a basin's edge, "
          f"which any change of the numerics moves)")

    methods = collections.Counter(np.concatenate([p["starts"].method for p in worst]))
    t_np, n_np = nonperiodic_rerun(X, ctx, worst, bs)
    print(f"worst-reading starts by how they ended: {dict(methods)}")
    print(f"never periodic: {n_np} starts ({n_np / (len(X) * nc * n_starts):.1%}), run to their cap; alone they take "
          f"{t_np:.1f} s CPU, {t_np / cpu_worst:.0%} of the worst reading's CPU time")
    n_orb = np.concatenate([p["n_orbits"] for p in worst])
    freq = np.array([c.frequency_Hz for c in ctx.study.conditions])
    orbits = [p["orbits"] for p in worst]
    deep = {f: sum(len(set(o.design[(o.stop_penetration > DEEP_PENETRATION) & (freq[o.condition] == f)]))
                   for o in orbits) for f in (2.0, 3.0)}
    print(f"designs with more than one steady state: {(n_orb > 1).any(axis=1).sum()} of {len(X)} "
          f"(in a 1 Hz condition: {(n_orb[:, freq == 1.0] > 1).any(axis=1).sum()}); worst differs from rest: "
          f"{np.concatenate([p['worst_differs'] for p in worst]).sum()}; with an orbit more than "
          f"{DEEP_PENETRATION * 1e3:.0f} mm past a stop at 2 / 3 Hz: {deep[2.0]} / {deep[3.0]}; "
          f"with a failed start: {(np.concatenate([p['n_failed_starts'] for p in worst]) > 0).any(axis=1).sum()}")

    t_ours, t_ref, ours, ref, calls = scipy_subset(X, ctx, args.subset)
    n_sub = len(ref)
    both = np.isfinite(ref) & np.isfinite(ours)
    rel = np.abs(ours[both] / ref[both] - 1.0)
    per_ref = t_ref / n_sub
    print(f"solve_ivp RK45 rtol 1e-6, 1 process: {t_ref:7.2f} s CPU for {n_sub} simulations from rest "
          f"({calls} rhs calls; {int((~np.isfinite(ref)).sum())} not periodic within 400 periods); "
          f"the compiled simulator {t_ours:.2f} s for the same")
    print(f"per-process ratio, from rest: {per_ref / (t_ours / n_sub):7.0f} x (per simulation, same subset); "
          f"over the whole from_rest run: {per_ref / (cpu_rest / (len(X) * nc)):7.0f} x")
    n_worst = len(X) * nc * n_starts
    print(f"projected solve_ivp loop: {per_ref * len(X) * nc:7.0f} s CPU for the from_rest work "
          f"({per_ref * len(X) * nc / wall_rest:.0f} x the parallel compiled run's wall time); at least "
          f"{per_ref * n_worst:7.0f} s CPU for the worst reading's starts (a start-from-rest's cost each; "
          f"per-process ratio at least {per_ref * n_worst / cpu_worst:.0f} x)")
    if rel.size:
        print(f"largest RMS difference to solve_ivp: {rel.max():.2e} relative ({rel.size} simulations)")


if __name__ == "__main__":
    main()
