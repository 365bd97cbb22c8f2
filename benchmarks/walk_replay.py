"""The refine stage's walk replayed on finished runs: what a change of the walk is worth, in a minute.

The walk (:func:`pipeline.stages.refine_walk.walk_extremes`, the ``anchor``
designs of ``infill.parquet``) comes last in refine: everything before it (the
samples, the rounds, the front check and the final designs) does not depend on
it. This script takes each run folder's designs before the walk, runs the walk
of the current code on them (the full model on the designs it plans, in
parallel; nothing is written), and prints the hypervolume of the verified
front before the walk, after the run's own walk and after the replay, with
each one's share of a best known hypervolume and the replay's exclusive
contribution per walker. With the code the run was made with, the replay
repeats the run's walk design for design. Six seeds of the paper study take
about a minute, where ``make replicates`` and the default seed take about 13.

    .venv/bin/python benchmarks/walk_replay.py [--config configs/paper.yaml] [--seeds 2025 1 2 3 4 5]
        [--designs 56] [--best 7170]

``--seeds``: the sample seeds of the run folders (``<run>`` for the config's
own seed, ``<run>-seed<k>`` for the others, as ``make replicates`` names
them; ``make all`` and ``make replicates`` first). ``--designs``: the walk's
budget (default: as many as the run's walk had). ``--best``: the hypervolume
the shares are taken of (default 7,170: the best known front of the paper
study, reference 1.1 x the baseline's full-model f1 / f2; see the README's
study section).
"""
from __future__ import annotations

import argparse
import sys
import time


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="configs/paper.yaml")
    ap.add_argument("--seeds", type=int, nargs="+", default=[2025, 1, 2, 3, 4, 5])
    ap.add_argument("--designs", type=int, help="the walk's budget (default: the run's walk's designs)")
    ap.add_argument("--best", type=float, default=7170.0, help="the hypervolume the shares are of")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()

    import numpy as np
    import pandas as pd
    from joblib import Parallel, delayed

    from pipeline.artifacts import ArtifactError, RunFolder
    from pipeline.config import ConfigError, load_config
    from pipeline.evaluation import simulate_batch
    from pipeline.moo import hypervolume, verified_front
    from pipeline.problem import objective_names
    from pipeline.problems import problem_of
    from pipeline.stages.refine_walk import walk_extremes

    try:
        base = load_config(args.config)
    except ConfigError as e:
        sys.exit(f"walk_replay: {e}")
    shares = []
    with Parallel(n_jobs=args.jobs) as parallel:
        for seed in args.seeds:
            name = base.run.name if seed == base.sample.seed else f"{base.run.name}-seed{seed}"
            try:
                cfg = load_config(args.config, [f"run.name={name}", f"sample.seed={seed}"])
                folder = RunFolder(cfg)
                # as the run wrote them: a change of the walk's code makes them stale, which is the point
                responses = folder.read("responses.parquet", current=False)
                infill = folder.read("infill.parquet", current=False)
                refine = folder.read("optimum.json", current=False)["refine"]
            except (ConfigError, ArtifactError, KeyError) as e:
                sys.exit(f"walk_replay: run {name}: {e} (make all / make replicates first)")
            problem = problem_of(cfg)
            names, variables = list(objective_names(problem)), problem.space.names
            ref = np.array([refine["reference_point"][o] for o in names], float)

            def hv(table):
                return hypervolume(table[names].to_numpy(float)[verified_front(table, names, variables)], ref)

            walked = infill["reason"].str.startswith("anchor").to_numpy()
            before = pd.concat([responses, infill[~walked].drop(columns=["round", "reason"])], ignore_index=True)
            run_walk = pd.concat([before, infill[walked].drop(columns=["round", "reason"])], ignore_index=True)

            def full_model(X, reasons, first_id, round_no):
                ids = np.arange(first_id, first_id + len(X))
                parts = parallel(delayed(simulate_batch)(X[j:j + 2], ids[j:j + 2], problem) for j in range(0, len(X), 2))
                resp = pd.concat([p[1] for p in parts], ignore_index=True)
                return resp.assign(round=np.int64(round_no), reason=list(reasons))

            budget = int(walked.sum()) if args.designs is None else args.designs
            t0 = time.perf_counter()
            walk = walk_extremes(before, int(run_walk["sample_id"].max()) + 1, 0, cfg.refine, problem, full_model,
                                 ref, budget)
            seconds = time.perf_counter() - t0
            after = pd.concat([before, walk.drop(columns=["round", "reason"])], ignore_index=True)
            walker = walk["reason"].str.extract(r"walk from the ([^,]+),")[0].to_numpy()
            exclusive = {w: hv(after) - hv(after.drop(index=len(before) + np.flatnonzero(walker == w)))
                         for w in dict.fromkeys(walker)}
            shares.append(hv(after) / args.best)
            print(f"{name}: before the walk {hv(before):.1f} ({hv(before) / args.best:.4f}); the run's walk of "
                  f"{int(walked.sum())} {hv(run_walk):.1f} ({hv(run_walk) / args.best:.4f}); the replay of "
                  f"{len(walk)} {hv(after):.1f} ({shares[-1]:.4f}) in {seconds:.1f} s; exclusive per walker: "
                  + ", ".join(f"{w} {g:.1f}" for w, g in exclusive.items()), flush=True)
    print(f"replay's share of {args.best:g}: min {min(shares):.4f}, mean {np.mean(shares):.4f} over "
          f"{len(shares)} runs")


if __name__ == "__main__":
    main()
