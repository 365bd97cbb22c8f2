"""What the surrogate costs: NSGA-II on the full model against the surrogate pipeline.

The model is fast enough to optimise directly. This script runs the same
NSGA-II (pymoo, the optimize stage's problem, repair and constraints) with the
full model in place of the metamodels, in parallel as the simulate stage
does, and compares it with the surrogate pipeline's verified front from a
finished run (``data/<run>/verification.csv``): simulations spent, wall
time, and the hypervolume of each front on the full model's values (feasible
points only, a common reference point).

    .venv/bin/python benchmarks/surrogate_audit.py [--config configs/paper.yaml] [--pop 40] [--gen 25]
"""
from __future__ import annotations

import argparse
import time

import numpy as np
import pandas as pd


class FullModelResponses:
    """f1, f2, max_rms of the full model, computed once per population and served as 'metamodels'."""

    def __init__(self, ctx, n_jobs, batch_size):
        self.ctx, self.n_jobs, self.batch_size = ctx, n_jobs, batch_size
        self._key = None
        self.n_designs = 0
        self.history = []

    def _evaluate(self, X):
        from joblib import Parallel, delayed

        from pipeline.stages.simulate import simulate_batch

        key = X.tobytes()
        if key == self._key:
            return
        parts = Parallel(n_jobs=self.n_jobs)(
            delayed(simulate_batch)(X[i:i + self.batch_size], np.arange(i, min(i + self.batch_size, len(X))), self.ctx)
            for i in range(0, len(X), self.batch_size))
        resp = pd.concat([p[1] for p in parts], ignore_index=True)
        self._values = {k: resp[k].to_numpy(float) for k in ("f1", "f2", "max_rms")}
        self._key = key
        self.n_designs += len(X)
        self.history.append(resp.assign(feasible=resp["feasible"].astype(bool)))

    def model(self, name):
        outer = self

        class _Response:
            def predict(self, X):
                outer._evaluate(np.ascontiguousarray(X, dtype=float))
                return outer._values[name]

        return _Response()


def hypervolume(F, ref):
    from pymoo.indicators.hv import HV

    F = np.asarray(F, float)
    F = F[np.all(F < ref, axis=1)]
    return float(HV(ref_point=np.asarray(ref, float))(F)) if len(F) else 0.0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="configs/paper.yaml")
    ap.add_argument("--pop", type=int, default=40)
    ap.add_argument("--gen", type=int, default=25)
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()

    from pipeline.artifacts import RunFolder
    from pipeline.config import ModelContext, load_config
    from pipeline.stages.optimize import SurrogateStudy, non_dominated, run_nsga2

    cfg = load_config(args.config)
    ctx = ModelContext(cfg)
    folder = RunFolder(cfg)
    ver = folder.read_table("verification.csv")
    base = ver[ver["role"] == "baseline"].iloc[0]
    ref = np.array([base["f1"], base["f2"]]) * 1.1  # the baseline, with a margin

    full = FullModelResponses(ctx, args.jobs, cfg.simulate.batch_size)
    study = SurrogateStudy({k: full.model(k) for k in ("f1", "f2", "max_rms")}, ctx)
    section = cfg.optimize.model_copy(update={"pop_size": args.pop, "n_gen": args.gen})
    t0 = time.perf_counter()
    X, F, G, stats = run_nsga2(study, section, ctx.lower, ctx.upper)
    t_direct = time.perf_counter() - t0
    seen = pd.concat(full.history, ignore_index=True)
    feas = seen[seen["feasible"]]
    Fd = feas[["f1", "f2"]].to_numpy(float)
    front_d = Fd[non_dominated(Fd)] if len(Fd) else Fd

    front_s = ver[(ver["role"] == "pareto") & ver["feasible"]][["f1", "f2"]].to_numpy(float)
    opt = ver[ver["role"] == "optimum"].iloc[0]
    timings = folder.manifest().get("timings", {})
    t_surrogate = sum(timings.get(s, 0.0) for s in ("simulate", "fit", "optimize", "verify"))
    n_cond = len(ctx.study.conditions)
    n_sur = cfg.sample.n_samples + int((ver["role"] != "baseline").sum())

    print(f"run                          : {cfg.run.name} ({n_cond} conditions, A = {cfg.study.amplitude_m:g} m)")
    print(f"reference point (1.1 x base) : f1 {ref[0]:.3f} m/s^2, f2 {ref[1]:.0f} N")
    print(f"surrogate pipeline           : {n_sur} designs = {n_sur * n_cond} simulations, "
          f"{t_surrogate:.0f} s (simulate + fit + optimize + verify, from the manifest)")
    print(f"  verified front             : {len(front_s)} feasible points, hypervolume {hypervolume(front_s, ref):.1f}")
    print(f"  chosen optimum (verified)  : f1 {opt['f1']:.3f}, f2 {opt['f2']:.0f} N")
    print(f"NSGA-II on the full model    : pop {args.pop} x {args.gen} gen, {full.n_designs} designs = "
          f"{full.n_designs * n_cond} simulations, {t_direct:.0f} s")
    print(f"  front (all designs seen)   : {len(front_d)} feasible points, hypervolume {hypervolume(front_d, ref):.1f}")
    if len(front_d):
        fn = (front_d - front_d.min(0)) / np.maximum(np.ptp(front_d, 0), 1e-12)
        k = front_d[np.argmin(fn.sum(axis=1))]
        print(f"  its knee point             : f1 {k[0]:.3f}, f2 {k[1]:.0f} N")
        print(f"  best f1 / best f2          : {front_d[:, 0].min():.3f} / {front_d[:, 1].min():.0f} N")
    print(f"  surrogate front's best f1 / f2: {front_s[:, 0].min():.3f} / {front_s[:, 1].min():.0f} N")


if __name__ == "__main__":
    main()
