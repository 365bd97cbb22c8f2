"""Speed and accuracy of the fit stage on a responses table.

Runs the fit stage's computation (:func:`pipeline.stages.fit.fit_metamodels`)
with the config's ``fit`` section on a responses table (default: the run
folder of the config, e.g. ``data/paper/responses.parquet``) and prints, per
response and candidate, the training-split fit time, the cross-validation time
(all folds), the test and CV R^2, which candidate was selected, and the stage
total (wall and CPU). ``--cv-search`` repeats the run with the CV folds
re-optimising their hyperparameters from scratch (``fit.cv_hyperparameters=
search``), to show what the fast CV's reuse of them changes. ``--refit``
times the refine stage's cheap refit (:func:`pipeline.stages.fit.refit`) on
the same table.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/fit.py [--config configs/paper.yaml]
        [--responses PATH] [--set fit.candidates=[gp_composed,gp]] [--cv-search] [--refit]
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path


def timed(fn, *args):
    """(result, wall seconds, CPU seconds of this process)."""
    wall, cpu = time.perf_counter(), time.process_time()
    out = fn(*args)
    return out, time.perf_counter() - wall, time.process_time() - cpu


def table(out, cv_folds):
    """One line per response x candidate."""
    v = out.validation.pivot_table(index=["response", "model"], columns="split",
                                   values=["r2", "fit_time_s"], aggfunc="first", sort=False)
    sel = out.validation.groupby(["response", "model"], sort=False)["selected"].first()
    lines = [f"{'response':8s} {'model':16s} {'fit [s]':>8s} {'CV [s]':>8s} {'R2 test':>8s} {'R2 CV':>8s}"]
    for (resp, model), row in v.iterrows():
        lines.append(f"{resp:8s} {model:16s} {row[('fit_time_s', 'test')]:8.3f} "
                     f"{row[('fit_time_s', 'cv')] * cv_folds:8.3f} {row[('r2', 'test')]:8.4f} "
                     f"{row[('r2', 'cv')]:8.4f}{'  selected' if sel[(resp, model)] else ''}")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="configs/paper.yaml")
    ap.add_argument("--responses", help="responses.parquet (default: the config's run folder)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="config override")
    ap.add_argument("--cv-search", action="store_true", help="also run with fit.cv_hyperparameters=search")
    ap.add_argument("--refit", action="store_true", help="also time refit() on the same table")
    args = ap.parse_args()

    import pandas as pd

    from pipeline.config import load_config
    from pipeline.problems import problem_of
    from pipeline.surrogates.fitting import fit_metamodels, refit

    cfg = load_config(args.config, overrides=args.set)
    ctx = problem_of(cfg)
    path = Path(args.responses) if args.responses else Path(cfg.run.data_dir) / cfg.run.name / "responses.parquet"
    if not path.is_file():
        raise SystemExit(f"no responses table at {path}: run `make simulate` or give --responses")
    responses = pd.read_parquet(path)
    print(f"{path}: {len(responses)} designs; candidates {', '.join(cfg.fit.candidates)}; "
          f"CV {cfg.fit.cv_folds} folds, hyperparameters {cfg.fit.cv_hyperparameters}")
    runs = [("", cfg.fit)]
    if args.cv_search:
        runs.append((" (CV re-optimising)", cfg.fit.model_copy(update={"cv_hyperparameters": "search"})))
    for label, section in runs:
        out, wall, cpu = timed(fit_metamodels, responses, section, ctx)
        print(table(out, section.cv_folds))
        print(f"fit stage total{label}: {wall:.2f} s wall, {cpu:.2f} s CPU")
    if args.refit:
        _, wall, cpu = timed(refit, out, responses, cfg.fit, ctx)
        print(f"refit (warm, {len(responses)} designs): {wall:.2f} s wall, {cpu:.2f} s CPU")


if __name__ == "__main__":
    main()
