"""What the surrogate costs: NSGA-II on the full model (the audit stage) against the surrogate pipeline.

A thin wrapper over the pipeline's ``audit`` stage (:mod:`pipeline.stages.audit`;
``make audit CONFIG=...`` or ``isu audit --config ...`` do the same): runs it
on the config (resumable; skipped when its outputs are current) and prints the
comparison the report shows (:func:`pipeline.problems.isu.report.audit.comparison`)
against a finished run of the surrogate pipeline in the same run folder
(``make all CONFIG=...`` first).

    .venv/bin/python benchmarks/surrogate_audit.py [--config configs/paper.yaml] [--pop 40] [--gen 25] [--jobs 2]
"""
from __future__ import annotations

import argparse
import sys


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="configs/paper.yaml")
    ap.add_argument("--pop", type=int, help="audit.pop_size (default: the config's)")
    ap.add_argument("--gen", type=int, help="audit.n_gen (default: the config's)")
    ap.add_argument("--jobs", type=int, help="audit.n_jobs (default: the config's)")
    args = ap.parse_args()

    import pandas as pd

    from pipeline import graph
    from pipeline.artifacts import ArtifactError
    from pipeline.config import ConfigError, load_config
    from pipeline.runner import run_stage
    from pipeline.stages import StageError
    from pipeline.problems.isu.report.audit import comparison

    sets = [f"audit.{key}={value}" for key, value in (("pop_size", args.pop), ("n_gen", args.gen),
                                                        ("n_jobs", args.jobs)) if value is not None]
    try:
        cfg = load_config(args.config, sets)
        folder = run_stage("audit", cfg, skip_current=True)
        report = graph.node("report")
        inputs = {name: folder.read(name) for name in ("responses.parquet", "verification.csv")}
        inputs.update({name: folder.read(name) for name in report.optional if folder.is_current(name)})
    except (ConfigError, ArtifactError, StageError) as e:
        sys.exit(f"surrogate_audit: {e}")
    audit = comparison(inputs, folder.manifest())
    rec = audit["record"]
    f1, f2 = audit["reference_point"]
    print(f"run {cfg.run.name}: {rec['n_conditions']} conditions, A = {cfg.study.amplitude_m:g} m; reference point "
          f"{rec['reference_rule']}: f1 {f1:.4g} m/s^2, f2 {f2:.5g} N")
    with pd.option_context("display.width", 200, "display.max_columns", 20):
        print(audit["table"].to_string(index=False))
    print(f"hypervolume ratio surrogate / direct: {audit['ratio']:.4f} "
          f"({audit['hypervolume_surrogate']:.1f} / {audit['hypervolume_direct']:.1f}); the surrogate pipeline "
          f"simulated {audit['designs_share']:.1%} of the audit's designs")
    knee = rec["knee"]
    if knee:
        print(f"the audit's knee point: f1 {knee['f1']:.4g} m/s^2, f2 {knee['f2']:.5g} N, design {knee['design']}")


if __name__ == "__main__":
    main()
