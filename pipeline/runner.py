"""Runs stages: reads each stage's inputs from the run folder, calls the stage
function with its config section, writes its outputs. The only place where
stages meet files.
"""
from __future__ import annotations

import time

from .artifacts import BatchStore, RunFolder, atomic_path
from .config import STAGES, Config, ModelContext

# Outputs of each stage (used to skip stages that are up to date in `isu run`).
OUTPUTS = {
    "sample": ["samples.parquet"],
    "simulate": ["simulations.parquet", "responses.parquet"],
    "fit": ["validation.csv", "predictions.csv", "metamodels"],
    "sensitivity": ["sobol.csv"],
    "optimize": ["pareto.csv", "optimum.json"],
    "verify": ["verification.csv", "verification_conditions.csv"],
    "report": [],
}

RESPONSE_COLUMNS = ["sample_id", "L1", "L3", "Dz", "Dd", "n", "L2", "status", "f1", "f2", "max_rms", "feasible"]


def run_sample(cfg: Config, folder: RunFolder, ctx: ModelContext):
    from .stages.sample import sample

    df = sample(cfg.sample, ctx.lower, ctx.upper, ctx.params)
    folder.write_table("samples.parquet", df, "sample")


def run_simulate(cfg, folder, ctx):
    from .stages.simulate import check_failures, simulate

    samples = folder.read_table("samples.parquet", columns=["sample_id", "L1", "L3", "Dz", "Dd", "n"])
    store = BatchStore(folder, cfg.lineage_hash("simulate"), cfg.simulate.batch_size)
    sims, resp = simulate(samples, cfg.simulate, ctx, store)
    folder.write_table("simulations.parquet", sims, "simulate")
    folder.write_table("responses.parquet", resp, "simulate")
    check_failures(resp, cfg.simulate)


def run_fit(cfg, folder, ctx):
    from .stages.fit import fit

    responses = folder.read_table("responses.parquet", columns=RESPONSE_COLUMNS)
    out = fit(responses, cfg.fit, ctx)
    folder.write_table("validation.csv", out.validation, "fit")
    folder.write_table("predictions.csv", out.predictions, "fit")
    folder.subdir("metamodels")
    for response, model in out.models.items():
        folder.write_object(f"metamodels/{response}.joblib", model)
    folder.write_json("metamodels/selection.json", out.selection, "fit")
    folder.register("metamodels", "fit")


def load_models(cfg, folder):
    folder.check("metamodels")
    selection = folder.read_json("metamodels/selection.json")
    return {r: folder.read_object(f"metamodels/{r}.joblib") for r in selection}


def run_sensitivity(cfg, folder, ctx):
    from .stages.sensitivity import sensitivity

    models = load_models(cfg, folder)
    df = sensitivity(models, cfg.sensitivity, ctx)
    folder.write_table("sobol.csv", df, "sensitivity")


def run_optimize(cfg, folder, ctx):
    from .stages.optimize import optimize

    models = load_models(cfg, folder)
    pareto, optimum = optimize(models, cfg.optimize, ctx)
    folder.write_table("pareto.csv", pareto, "optimize")
    folder.write_json("optimum.json", optimum, "optimize")


def run_verify(cfg, folder, ctx):
    from .stages.verify import verify

    pareto = folder.read_table("pareto.csv")
    optimum = folder.read_json("optimum.json")
    table, conditions = verify(pareto, optimum, cfg.verify, ctx)
    folder.write_table("verification.csv", table, "verify")
    folder.write_table("verification_conditions.csv", conditions, "verify")


def run_report(cfg, folder, ctx):
    from .stages.report import report

    inputs = {}
    for name in ("samples.parquet", "simulations.parquet", "responses.parquet", "validation.csv",
                 "predictions.csv", "sobol.csv", "pareto.csv", "verification.csv", "verification_conditions.csv"):
        inputs[name.split(".")[0]] = folder.read_table(name)
    inputs["optimum"] = folder.read_json("optimum.json")
    manifest = folder.manifest()
    out = report(inputs, manifest, cfg, ctx)
    rdir = folder.subdir("report")
    for name, png in out.figures.items():
        with atomic_path(rdir / name) as tmp:
            tmp.write_bytes(png)
    for name, text in out.documents.items():
        with atomic_path(rdir / name) as tmp:
            tmp.write_text(text, encoding="utf-8")
    for name, df in out.tables.items():
        with atomic_path(rdir / name) as tmp:
            df.to_csv(tmp, index=False)


RUNNERS = {
    "sample": run_sample,
    "simulate": run_simulate,
    "fit": run_fit,
    "sensitivity": run_sensitivity,
    "optimize": run_optimize,
    "verify": run_verify,
    "report": run_report,
}


def run_stage(stage: str, cfg: Config, log=print):
    """Run one stage and record its wall time in the manifest."""
    folder = RunFolder(cfg)
    folder.write_config()
    ctx = ModelContext(cfg)
    t0 = time.perf_counter()
    log(f"[{cfg.run.name}] {stage} ...")
    RUNNERS[stage](cfg, folder, ctx)
    dt = time.perf_counter() - t0
    folder.record_timing(stage, dt)
    log(f"[{cfg.run.name}] {stage} done in {dt:.1f} s")
    return folder


def up_to_date(stage: str, folder: RunFolder) -> bool:
    outs = OUTPUTS[stage]
    return bool(outs) and all(folder.is_current(o) for o in outs)


def run_all(cfg: Config, force=False, log=print):
    """Every stage in order; stages whose outputs match the config are skipped unless ``force``."""
    folder = RunFolder(cfg)
    for stage in STAGES:
        if not force and up_to_date(stage, folder):
            log(f"[{cfg.run.name}] {stage}: up to date, skipped")
            continue
        run_stage(stage, cfg, log=log)
    return folder
