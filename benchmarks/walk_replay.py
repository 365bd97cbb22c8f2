"""The refine stage's walk and gaps replayed on finished runs: what a change of either is worth, in a minute.

The walk (:func:`pipeline.stages.refine_walk.walk_extremes`, the ``anchor``
designs of ``infill.parquet``) and then the gaps (:func:`pipeline.stages.
refine_gaps.fill_gaps`, the ``gap`` designs) come last in refine: everything
before them (the samples, the rounds, the front check and the final designs)
does not depend on them. This script takes each run folder's designs before
the walk, runs the walk and the gaps of the current code on them (the full
model on the designs they plan, in parallel; nothing is written), and prints
the hypervolume of the verified front before the walk, after the run's own
walk and gaps and after the replay's walk and its gaps, with each one's share
of a best known hypervolume and the replay's exclusive contribution per
walker. With the code the run was made with, the replay repeats the run's
walk and gaps design for design. Six seeds of the paper study take about
30 s, where ``make replicates`` and the default seed take about 8 minutes.

    .venv/bin/python benchmarks/walk_replay.py [--config configs/paper.yaml] [--seeds 2025 1 2 3 4 5]
        [--designs 56] [--gaps 20] [--best 7170] [--set refine.walk_minimax=true]

``--seeds``: the sample seeds of the run folders (``<run>`` for the config's
own seed, ``<run>-seed<k>`` for the others, as ``make replicates`` names
them; ``make all`` and ``make replicates`` first). ``--designs``: the walk's
budget (default: as many as the run's walk had); ``--gaps``: the gaps' (default:
as many as the run's gap designs); ``--reserve``: the run's walk and gaps
shared anew, the gaps keeping this many of them (the walk the rest, up to
``--designs``). ``--set``: config overrides for the replay (the run folders are the
config's own). ``--best``: the hypervolume
the shares are taken of (default: the config's
``replicates.reference_hypervolume``, 7,170 for the paper study: the best
known front, reference 1.1 x the baseline's full-model f1 / f2).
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
    ap.add_argument("--gaps", type=int, help="the gaps' budget (default: the run's gap designs)")
    ap.add_argument("--reserve", type=int, help="the run's walk and gaps shared anew: the gaps keep this many")
    ap.add_argument("--best", type=float, help="the hypervolume the shares are of (default: the config's "
                    "replicates.reference_hypervolume)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a config override for the replay, e.g. refine.walk_minimax=true (repeatable)")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()

    import numpy as np
    import pandas as pd
    from joblib import Parallel, delayed

    from pipeline.artifacts import ArtifactError, RunFolder
    from pipeline.config import ConfigError, load_config
    from pipeline.evaluation import simulate_batch
    from pipeline.problem import objective_names
    from pipeline.problems import problem_of
    from pipeline.replicates import seed_config
    from pipeline.stages.refine import INFILL_CHUNK, front_hypervolume
    from pipeline.stages.refine_gaps import fill_gaps
    from pipeline.stages.refine_walk import walk_extremes

    try:
        best = args.best or load_config(args.config).replicates.reference_hypervolume
    except ConfigError as e:
        sys.exit(f"walk_replay: {e}")
    if not best:
        sys.exit("walk_replay: no hypervolume to take the shares of: give --best or replicates.reference_hypervolume")
    shares = []
    with Parallel(n_jobs=args.jobs) as parallel:
        for seed in args.seeds:
            name = f"seed {seed}"
            try:
                cfg = seed_config(args.config, args.set, seed)
                folder, name = RunFolder(cfg), cfg.run.name
                # as the run wrote them: a change of the walk's code makes them stale, which is the point
                responses = folder.read("responses.parquet", current=False)
                infill = folder.read("infill.parquet", current=False)
                refine = folder.read("optimum.json", current=False)["refine"]
            except (ConfigError, ArtifactError, KeyError) as e:
                sys.exit(f"walk_replay: run {name}: {e} (make all / make replicates first)")
            problem = problem_of(cfg)
            ref = np.array([refine["reference_point"][o] for o in objective_names(problem)], float)

            def hv(table):
                return front_hypervolume(table, ref, problem)

            walked = infill["reason"].str.startswith("anchor").to_numpy()
            gapped = infill["reason"].str.startswith("gap").to_numpy()
            before = pd.concat([responses, infill[~walked & ~gapped].drop(columns=["round", "reason"])],
                               ignore_index=True)
            run_last = pd.concat([before, infill[walked | gapped].drop(columns=["round", "reason"])],
                                 ignore_index=True)

            def full_model(X, reasons, first_id, round_no):
                ids = np.arange(first_id, first_id + len(X))
                parts = parallel(delayed(simulate_batch)(X[j:j + INFILL_CHUNK], ids[j:j + INFILL_CHUNK], problem)
                                 for j in range(0, len(X), INFILL_CHUNK))
                resp = pd.concat([p[1] for p in parts], ignore_index=True)
                return resp.assign(round=np.int64(round_no), reason=list(reasons))

            budget = int(walked.sum()) if args.designs is None else args.designs
            gap_budget = int(gapped.sum()) if args.gaps is None else args.gaps
            if args.reserve is not None:
                total = int(walked.sum() + gapped.sum())
                gap_budget = min(args.reserve, total)
                budget = min(budget if args.designs is not None else total, total - gap_budget)
            t0 = time.perf_counter()
            first = int(run_last["sample_id"].max()) + 1
            walk = walk_extremes(before, first, 0, cfg.refine, problem, full_model, ref, budget)
            after = pd.concat([before, walk.drop(columns=["round", "reason"])], ignore_index=True)
            gaps = fill_gaps(after, first + len(walk), 1000, cfg.refine, problem, full_model, ref, gap_budget)
            seconds = time.perf_counter() - t0
            last = pd.concat([after, gaps.drop(columns=["round", "reason"])], ignore_index=True)
            walker = walk["reason"].str.extract(r"walk from the ([^,]+),")[0].to_numpy()
            exclusive = {w: hv(last) - hv(last.drop(index=len(before) + np.flatnonzero(walker == w)))
                         for w in dict.fromkeys(walker)}
            shares.append(hv(last) / best)
            print(f"{name}: before the walk {hv(before):.1f} ({hv(before) / best:.4f}); the run's walk of "
                  f"{int(walked.sum())} and {int(gapped.sum())} gaps {hv(run_last):.1f} ({hv(run_last) / best:.4f}); "
                  f"the replay's walk of {len(walk)} {hv(after):.1f} ({hv(after) / best:.4f}), with {len(gaps)} gaps "
                  f"{hv(last):.1f} ({shares[-1]:.4f}) in {seconds:.1f} s; exclusive per walker: "
                  + ", ".join(f"{w} {g:.1f}" for w, g in exclusive.items()), flush=True)
    print(f"replay's share of {best:g}: min {min(shares):.4f}, mean {np.mean(shares):.4f} over "
          f"{len(shares)} runs")


if __name__ == "__main__":
    main()
