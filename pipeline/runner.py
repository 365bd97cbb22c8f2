"""Runs stages as :data:`pipeline.graph.GRAPH` declares them: reads a node's
inputs from the run folder, calls its function with its config section, writes
its outputs. The only place where stages meet files.
"""
from __future__ import annotations

import importlib
import time

from . import graph
from .artifacts import RunFolder, remove_temporary
from .checkpoints import BatchStore, RoundStores
from .config import STAGES, Config
from .problems import problem_of
from .stages import StageError

#: Outputs of each stage (used to skip stages that are up to date).
OUTPUTS = {n.name: n.outputs for n in graph.GRAPH}
#: The prefix of a companion run's artifact among a stage's inputs (:attr:`pipeline.graph.Node.companion`).
COMPANION = "companion:"


def _resource(kind: str, node: graph.Node, cfg: Config, folder: RunFolder):
    """The extra keyword argument ``kind`` of a stage function (:attr:`pipeline.graph.Node.resources`)."""
    if kind == "store":  # the stage's checkpoints (<stage>_batches/), per lineage and batch size
        return BatchStore(folder, cfg.lineage_hash(node.name), getattr(cfg, node.section_name).batch_size,
                          root=f"{node.name}_batches", stage=node.name)
    if kind == "round_stores":  # the refine stage's checkpoints, a BatchStore per round
        return RoundStores(folder, cfg.lineage_hash(node.name))
    if kind == "manifest":
        return folder.manifest()
    raise ValueError(f"stage {node.name}: unknown resource {kind!r} (known: store, round_stores, manifest)")


def stage_function(node: graph.Node):
    """Import the function ``module:name`` of a node."""
    module_name, func_name = node.func.split(":")
    module = importlib.import_module(module_name)
    func = getattr(module, func_name, None)
    if func is None:
        raise StageError(f"stage {node.name}: {module_name} has no function {func_name!r}")
    return func


def call_stage(node: graph.Node, cfg: Config, folder: RunFolder, problem, read=None) -> dict:
    """Read the inputs of ``node`` (its optional ones when they are current), run its function, check it
    returned exactly its outputs. ``read`` (a dict) receives the content digest of each input read."""
    names = [*node.inputs, *(name for name in node.optional if folder.is_current(name))]
    inputs = {name: folder.read(name) for name in names}
    if read is not None:
        read.update({name: folder.content(name) for name in names})
    for name, digest in companion_digests(node, folder).items():
        if digest is not None:
            inputs[name] = folder.read_companion(name.removeprefix(COMPANION))
            if read is not None:
                read[name] = digest
    resources = {kind: _resource(kind, node, cfg, folder) for kind in node.resources}
    out = stage_function(node)(inputs, getattr(cfg, node.section_name, None), problem, **resources)
    missing = [name for name in node.outputs if name not in out]
    extra = [name for name in out if name not in node.outputs]
    if missing or extra:
        raise StageError(f"stage {node.name} returned {sorted(out)}; the graph declares {list(node.outputs)} "
                         f"(missing {missing}, undeclared {extra})")
    return out


def run_stage(stage: str, cfg: Config, log=print, skip_current=False):
    """Run one stage and record its wall time in the manifest.

    Holds the run folder's lock of the stage (:meth:`RunFolder.stage_lock`):
    a second process running the same stage waits. With ``skip_current`` a
    stage whose outputs are current once the lock is held is skipped (so the
    waiting process does not compute them again).
    """
    node = graph.node(stage)
    folder = RunFolder(cfg)
    with folder.stage_lock(stage, log=log):
        if skip_current and up_to_date(stage, folder):
            log(f"[{cfg.run.name}] {stage}: up to date, skipped")
            return folder
        folder.write_config()
        for name in node.outputs:  # unfinished writes of a killed run of this stage
            remove_temporary(folder.path, name)
            if (folder.path / name).is_dir():
                remove_temporary(folder.path / name)
        problem = problem_of(cfg)
        t0 = time.perf_counter()
        log(f"[{cfg.run.name}] {stage} ...")
        read = {}
        out = call_stage(node, cfg, folder, problem, read=read)
        for name in node.outputs:
            folder.write(name, out[name], stage, inputs=read)
        dt = time.perf_counter() - t0
        folder.record_timing(stage, dt)
    log(f"[{cfg.run.name}] {stage} done in {dt:.1f} s")
    return folder


def companion_digests(node: graph.Node, folder: RunFolder) -> dict:
    """``"companion:<name>"`` -> the digest of each companion artifact ``node`` reads (None: not there)."""
    return {COMPANION + name: folder.companion_content(name) for name in node.companion}


def up_to_date(stage: str, folder: RunFolder) -> bool:
    """True when every output of ``stage`` is current (its files the ones the stage wrote), the inputs it
    was made from are unchanged (a companion run's too: changed, appeared or gone), and no current optional
    input was written after them (the manifest's ``written`` times; ``make``'s ``touch`` does not change
    them)."""
    outs = OUTPUTS[stage]
    if not (outs and all(folder.is_current(o) for o in outs)):
        return False
    entries = folder.manifest()["artifacts"]
    if any(folder.content(name) != digest for o in outs for name, digest in entries[o]["inputs"].items()
           if not name.startswith(COMPANION)):
        return False
    companion = companion_digests(graph.node(stage), folder)
    if any(entries[o]["inputs"].get(name) != digest for o in outs for name, digest in companion.items()):
        return False
    written = {name: entry.get("written", "") for name, entry in entries.items()}
    made = min(written[o] for o in outs)
    return not any(folder.is_current(name) and written[name] > made for name in graph.node(stage).optional)


def stage_dependencies(stages=STAGES):
    """Stage -> the stages among ``stages`` that write one of its inputs or optional inputs."""
    producer = {out: n.name for n in graph.GRAPH for out in n.outputs}
    return {s: {producer[a] for a in graph.node(s).inputs + graph.node(s).optional
                if producer.get(a) in stages and producer[a] != s} for s in stages}


def run_all(cfg: Config, force=False, log=print, jobs=None, stages=STAGES):
    """Every stage but the on-demand ones (:data:`~pipeline.config.STAGES`), in one process.

    A stage starts once the stages that write its inputs are done; up to
    ``jobs`` (default ``cfg.run.jobs``) run side by side in threads (after
    refine: sensitivity, verify and trajectories; their heavy work is in
    numpy and in worker processes, and the run folder's locks keep the
    manifest whole). Stages whose outputs match the config are skipped
    unless ``force``. A failing stage lets the running ones finish, then raises.
    ``stages``: the stages to run (default every one but the on-demand ones),
    each after those of them it reads.
    """
    from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait

    jobs = max(cfg.run.jobs if jobs is None else int(jobs), 1)
    needs = stage_dependencies(stages)
    pending, done, running, failed = list(stages), set(), {}, None
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        while pending or running:
            ready = [s for s in pending if needs[s] <= done] if failed is None else []
            for s in ready[:jobs - len(running)]:
                pending.remove(s)
                running[pool.submit(run_stage, s, cfg, log, not force)] = s
            if not running:
                break
            finished, _ = wait(running, return_when=FIRST_COMPLETED)
            for f in finished:
                stage = running.pop(f)
                if f.exception() is not None:
                    failed = failed or f.exception()
                else:
                    done.add(stage)
    if failed is not None:
        raise failed
    return RunFolder(cfg)

