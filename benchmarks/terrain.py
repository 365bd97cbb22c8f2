"""Speed of the terrain study's simulate work (MODEL.md section 9), against a plain solve_ivp loop.

Runs the terrain study's runs for N designs (default 380, the sample stage's
Latin hypercube of the config) x its 9 conditions (class D, 5/10/15 m/s x
20/70/120 degC) x 3 roads, each 10 s of settling + 60 s of window, in
batches of ``--batch`` designs over ``--jobs`` worker processes; prints wall
and CPU time, then times, in this process, a plain
``scipy.integrate.solve_ivp`` (RK45, rtol 1e-6, the exact sum of cosines at
every call) on a subset of the same runs and the compiled kernel on the same,
and prints the per-run ratio and the largest a_w difference.

    .venv/bin/python benchmarks/terrain.py [--designs 380] [--subset 2] [--jobs 2] [--batch 10]
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np


def run_batch(X, settings, params, eos):
    """One worker call: the terrain study for a batch of designs, with this process's CPU time."""
    from threadpoolctl import threadpool_limits

    from pipeline.model.terrain import evaluate_terrain

    t0 = time.process_time()
    with threadpool_limits(1):
        r = evaluate_terrain(X, settings, params, eos=eos)
    return {"cpu": time.process_time() - t0, "status": r.runs.status, "f1": r.f1,
            "stop": r.runs.stop_time_share, "aw": r.runs.weighted_rms_acceleration}


def scipy_subset(X, settings, params, eos, n):
    """solve_ivp and the compiled kernel on the first design's first n conditions (seed 1): CPU times and a_w."""
    from pipeline.model.terrain import TerrainSettings, simulate_roads
    from pipeline.model.terrain.scipy_ref import simulate_road_scipy

    num = TerrainSettings()
    conds = [settings.conditions[j] for j in np.linspace(0, len(settings.conditions) - 1, n).astype(int)]
    t0 = time.process_time()
    ref = [simulate_road_scipy(X[0], c.temperature_C, c.speed_m_s, c.road_class, settings.seeds[0], params,
                               num.t_settle, num.t_window, rtol=1e-6, atol=1e-9, eos=eos) for c in conds]
    t_ref = time.process_time() - t0
    t0 = time.process_time()
    ours = simulate_roads(*X[0], [c.temperature_C for c in conds], [c.speed_m_s for c in conds],
                          [c.road_class for c in conds], settings.seeds[0], params, eos=eos)
    t_ours = time.process_time() - t0
    aw_ref = np.array([r.get("weighted_rms_acceleration", np.nan) for r in ref])
    return t_ref, t_ours, aw_ref, ours.weighted_rms_acceleration, sum(r["rhs_calls"] for r in ref), conds


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", type=int, default=380)
    ap.add_argument("--subset", type=int, default=2, help="runs (first design, spread conditions) for solve_ivp")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--batch", type=int, default=10, help="designs per worker call")
    ap.add_argument("--config", default="configs/paper.yaml", help="its sample and design_space sections")
    args = ap.parse_args()

    from joblib import Parallel, delayed

    from pipeline.config import load_config
    from pipeline.model.terrain import TerrainSettings, TerrainStudySettings
    from pipeline.problems import problem_of
    from pipeline.stages.sample import sample

    cfg = load_config(args.config, overrides=[f"sample.n_samples={args.designs}"])
    ctx = problem_of(cfg)
    X = sample(cfg.sample, ctx)[["L1", "L3", "Dz", "Dd", "n"]].to_numpy(float)
    settings = TerrainStudySettings()
    quick = TerrainStudySettings(speeds=(5.0,), temperatures_C=(20.0,), seeds=(1,))
    Parallel(n_jobs=args.jobs)(delayed(run_batch)(X[i:i + 1], quick, ctx.params, ctx.eos) for i in range(args.jobs))

    t0 = time.perf_counter()
    parts = Parallel(n_jobs=args.jobs)(delayed(run_batch)(X[b:b + args.batch], settings, ctx.params, ctx.eos)
                                       for b in range(0, len(X), args.batch))
    wall = time.perf_counter() - t0
    cpu = sum(p["cpu"] for p in parts)
    status = np.concatenate([p["status"] for p in parts])
    stop = np.concatenate([p["stop"] for p in parts])
    n_runs = len(status)
    num = TerrainSettings()
    print(f"terrain study: {len(X)} designs x {len(settings.conditions)} conditions x {len(settings.seeds)} roads "
          f"= {n_runs} runs of {num.t_settle:g} s + {num.t_window:g} s; step {num.step * 1e3:g} ms, Wk at "
          f"{num.sample_rate:g} Hz; {args.jobs} processes, batches of {args.batch} designs")
    print(f"wall {wall:7.1f} s, CPU {cpu:7.1f} s ({n_runs / cpu:6.1f} runs per CPU-second); "
          f"{(status != 'ok').sum()} runs failed; {(stop > 0).sum()} runs touched a stop")

    t_ref, t_ours, aw_ref, aw_ours, calls, conds = scipy_subset(X, settings, ctx.params, ctx.eos, args.subset)
    which = ", ".join(f"{c.road_class} {c.speed_m_s:g} m/s {c.temperature_C:g} degC" for c in conds)
    print(f"solve_ivp RK45 rtol 1e-6, 1 process: {t_ref:7.1f} s CPU for {len(conds)} runs ({which}; {calls} rhs "
          f"calls); the compiled kernel {t_ours:.3f} s for the same (road tables included)")
    per_ref = t_ref / len(conds)
    print(f"per-process ratio: {per_ref / (t_ours / len(conds)):7.0f} x on the subset, {per_ref / (cpu / n_runs):7.0f} x "
          f"over the whole run; projected solve_ivp loop {per_ref * n_runs / 3600:6.1f} CPU-hours "
          f"({per_ref * n_runs / wall:.0f} x the parallel compiled run's wall time)")
    print(f"a_w against solve_ivp at rtol 1e-6: largest difference {np.nanmax(np.abs(aw_ours / aw_ref - 1)):.1e} relative")


if __name__ == "__main__":
    main()
