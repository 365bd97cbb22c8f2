"""The pipeline's stage graph, declared once (the way a Kedro pipeline is a list of nodes).

Each :class:`Node` names a stage's function, the artifacts it reads and
writes, the config keys its own computation reads and its source files.
Everything else is derived from :data:`GRAPH` here: the run order
(:func:`run_order`, by :class:`graphlib.TopologicalSorter` over the inputs
and outputs), the
upstream stages of a stage, its lineage (the config keys and code its outputs
depend on), which stage writes an artifact (for "rerun `make <stage>`"
messages), the CLI's stage subcommands, ``isu run`` (every stage but the
on-demand ones, :func:`default_stages`) and the report's stage order. The
Makefile is written by hand; ``tests/unit/test_graph.py`` checks its stage
targets and prerequisites against this graph.

Adding a stage: a module in ``pipeline/stages/`` with a ``run`` function, one
:class:`Node` below, its config section in :mod:`pipeline.config`, a Makefile
target.

The stage function contract::

    run(inputs: dict[str, object], section, problem: Problem, **resources) -> dict[str, object]

``inputs`` maps the node's input artifact names (with extension) to their
contents, ``section`` is the node's config section (None when the problem has
no such section), ``problem`` the :class:`~pipeline.problem.Problem` the config
names (``problem.config`` is the whole config),
``resources`` the node's :attr:`Node.resources`; the function returns exactly
the node's outputs. What an artifact name holds in memory is fixed by its
form (:mod:`pipeline.artifacts` reads and writes it): ``*.parquet`` and
``*.csv`` a DataFrame, ``*.json`` a JSON-able dict, ``metamodels`` and
``metamodels_<suffix>`` a dict response -> fitted metamodel, ``report`` a
dict file name -> bytes, str or DataFrame.

This module imports nothing from the package: it is data.
"""
from __future__ import annotations

from dataclasses import dataclass
from graphlib import TopologicalSorter


@dataclass(frozen=True)
class Node:
    """One stage of the pipeline.

    Attributes
    ----------
    name : str
        Stage name = CLI subcommand ``isu <name>`` = make target.
    func : str
        ``"module:function"``, imported when the stage runs.
    inputs : tuple of str
        Artifact names it reads; each is written by exactly one upstream node.
    optional : tuple of str
        Artifact names it reads only when they exist and are current (written
        by an earlier node, e.g. an on-demand one); they are passed in
        ``inputs`` only then, and are not part of its lineage or upstream. A
        stage is also out of date when one of them is current and newer than
        its outputs.
    outputs : tuple of str
        Artifact names it writes. The first is the stage's file in the Makefile
        (see :func:`make_file`).
    params : tuple of str
        Config keys its own computation reads: a section (``"sample"``) or a
        dotted key (``"simulate.max_failed_share"``), or a placeholder of the
        problem's keys (``"@space"``: what its design space and derived
        quantities read; ``"@model"``: what its full model reads;
        ``"@figures"``: what its own figures read; each problem class's
        ``LINEAGE``). Its lineage is these and the params of every upstream node.
    code : tuple of str
        Source globs relative to ``pipeline/``, or ``"@code"``, the problem's
        own (its class's ``CODE``), or ``"@report"``, its report's (its class's
        ``REPORT_CODE``, none by default); its code digest covers these and the
        code of every upstream node.
    section : str or None
        Config section passed to the function (None: the node's name).
    companion : tuple of str
        Artifact names of the companion run (``run.companion``: another
        study's run folder) it reads when they are there and their files are
        the ones their stage wrote; passed in ``inputs`` as
        ``"companion:<name>"`` only then. Their digests are recorded like an
        input's: the stage is out of date when one changes, appears or goes.
    on_demand : bool
        Not run by ``isu run`` / ``make all`` (:func:`default_stages`); only by
        its own command (``isu <name>``, ``make <name>``).
    resources : tuple of str
        Extra keyword arguments the runner passes: ``"store"`` (the stage's
        checkpoint :class:`~pipeline.checkpoints.BatchStore`, under
        ``<stage>_batches/``),
        ``"round_stores"`` (the refine stage's checkpoints, a
        :class:`~pipeline.artifacts.RoundStores`), ``"manifest"`` (the run's
        manifest dict).
    """

    name: str
    func: str
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    params: tuple[str, ...]
    code: tuple[str, ...]
    section: str | None = None
    resources: tuple[str, ...] = ()
    optional: tuple[str, ...] = ()
    companion: tuple[str, ...] = ()
    on_demand: bool = False

    @property
    def section_name(self) -> str:
        """The config section the function receives."""
        return self.section or self.name


_MODEL_CODE = "@code"  # the problem's full model (the ISU's: pipeline/model/, pure functions, and its package)
_SEAM_CODE = ("problem.py", "problems/__init__.py")

_NODES: tuple[Node, ...] = (  # in reading order; GRAPH is their run order
    Node("sample", "pipeline.stages.sample:run",
         inputs=(), outputs=("samples.parquet",),
         params=("@space", "sample"),
         code=("stages/sample.py", *_SEAM_CODE, _MODEL_CODE)),
    Node("simulate", "pipeline.stages.simulate:run",
         inputs=("samples.parquet",), outputs=("simulations.parquet", "responses.parquet"),
         params=("@model", "simulate.max_failed_share"),  # n_jobs, batch_size: same results
         code=("stages/simulate.py", "evaluation.py", "workers.py", _MODEL_CODE), resources=("store",)),
    Node("fit", "pipeline.stages.fit:run",
         inputs=("responses.parquet",), outputs=("validation.csv", "predictions.csv", "metamodels_initial"),
         params=("fit",), code=("stages/fit.py", "surrogates/*.py", "jsonable.py")),
    Node("optimize", "pipeline.stages.optimize:run",
         inputs=("metamodels_initial",), outputs=("pareto_initial.csv", "optimum_initial.json"),
         params=("optimize.pop_size", "optimize.n_gen", "optimize.restarts", "optimize.seed", "optimize.selection",
                 "optimize.weights", "optimize.bound", "optimize.polish", "optimize.decision_share"),  # n_jobs: same results
         code=("stages/optimize.py", "moo/*.py", "jsonable.py")),
    Node("refine", "pipeline.stages.refine:run",
         inputs=("responses.parquet", "metamodels_initial", "pareto_initial.csv", "optimum_initial.json"),
         outputs=("infill.parquet", "refine_history.csv", "metamodels", "pareto.csv", "optimum.json"),
         params=("refine.max_rounds", "refine.batch_size", "refine.boundary_designs", "refine.max_designs",
                 "refine.tol_f1", "refine.tol_f2", "refine.hv_share", "refine.uncertain_band", "refine.seed",
                 "refine.n_gen", "refine.hyperparameters", "refine.hyperparameters_after_miss", "refine.miss_designs", "refine.refuted_radius",
                 "refine.optimism", "refine.final_designs", "refine.anchor_designs", "refine.gap_designs",
                 "refine.walk_minimax",
                 "refine.proposal_stop_probability",
                 "verify.verify_front", "verify.front_points",  # the front check
                 "audit.reference_factor", "audit.reference_point"),  # n_jobs: same results
         code=("stages/refine*.py", "moo/*.py"), resources=("round_stores",)),
    Node("sensitivity", "pipeline.stages.sensitivity:run",
         inputs=("metamodels",), outputs=("sobol.csv",),  # the final (refined) metamodels
         params=("sensitivity",), code=("stages/sensitivity.py",)),
    Node("verify", "pipeline.stages.verify:run",
         inputs=("pareto.csv", "optimum.json"), outputs=("verification.csv", "verification_conditions.csv"),
         params=("verify",), code=("stages/verify.py", "moo/*.py", "evaluation.py")),
    Node("trajectories", "pipeline.stages.trajectories:run",  # the baseline's runs, the chosen optimum's basins
         inputs=("optimum.json",),  # and the reference designs and recommendations in both studies
         outputs=("trajectories.parquet", "static_curves.parquet", "trajectories.json", "basins.parquet",
                  "companion.csv"),
         params=("@model", "@figures"),  # Fig. 12 and the basins run at the study amplitude
         code=("stages/trajectories.py", "jsonable.py", _MODEL_CODE), section="trajectories",
         companion=("optimum.json",)),
    Node("audit", "pipeline.stages.audit:run",  # NSGA-II on the full model: thousands of designs, on demand
         inputs=(), outputs=("audit_front.csv", "audit.json"),
         params=("@model", "@space", "audit.pop_size", "audit.n_gen", "audit.seed",
                 "audit.reference_factor", "audit.reference_point"),  # n_jobs, batch_size: same results
         code=("stages/audit.py", "moo/*.py", "evaluation.py", "workers.py", "jsonable.py", *_SEAM_CODE,
               _MODEL_CODE),
         resources=("store",), on_demand=True),
    Node("report", "pipeline.stages.report:run",
         inputs=("samples.parquet", "simulations.parquet", "responses.parquet", "validation.csv",
                 "predictions.csv", "sobol.csv", "pareto.csv", "optimum.json", "refine_history.csv", "verification.csv",
                 "verification_conditions.csv", "trajectories.parquet", "static_curves.parquet",
                 "trajectories.json", "basins.parquet", "companion.csv"),
         outputs=("report",), params=("report",),
         code=("stages/report.py", "report/*.py", "moo/*.py", *_SEAM_CODE, _MODEL_CODE, "@report", "templates/*"),
         resources=("manifest",), optional=("infill.parquet", "audit_front.csv", "audit.json")),
)



def run_order(nodes) -> tuple[Node, ...]:
    """``nodes`` in a run order: every node after the writers of its inputs and optional inputs.

    :class:`graphlib.TopologicalSorter` over the artifacts each node reads
    and writes (a cycle raises :class:`graphlib.CycleError`); of the stages
    ready at once, the first declared runs first, so the order is
    deterministic and keeps the declaration's where the graph allows it.
    """
    nodes = tuple(nodes)
    made_by = {out: n.name for n in nodes for out in n.outputs}
    sorter = TopologicalSorter({n.name: {made_by[a] for a in (*n.inputs, *n.optional) if a in made_by}
                                for n in nodes})
    sorter.prepare()
    rank = {n.name: i for i, n in enumerate(nodes)}
    by_name = {n.name: n for n in nodes}
    ready, order = [], []
    while sorter.is_active():
        ready = sorted({*ready, *sorter.get_ready()}, key=rank.get)
        first = ready.pop(0)
        order.append(by_name[first])
        sorter.done(first)
    return tuple(order)


#: The stages in run order (:func:`run_order`: every input is written by an earlier node).
GRAPH: tuple[Node, ...] = run_order(_NODES)

#: The file that stands for a folder artifact in the Makefile (make cannot date a folder).
FOLDER_FILES = {"metamodels_initial": "metamodels_initial/selection.json", "metamodels": "metamodels/selection.json",
                "report": "report/report.html"}


def stage_names() -> tuple[str, ...]:
    """Stage names in run order (every stage, the on-demand ones included)."""
    return tuple(n.name for n in GRAPH)


def default_stages() -> tuple[str, ...]:
    """The stages ``isu run`` and ``make all`` run, in order: every stage but the on-demand ones."""
    return tuple(n.name for n in GRAPH if not n.on_demand)


def node(name: str) -> Node:
    """The node of stage ``name``; ValueError naming the stages when there is none."""
    for n in GRAPH:
        if n.name == name:
            return n
    raise ValueError(f"unknown stage {name!r}; stages: {', '.join(stage_names())}")


def producers() -> dict[str, str]:
    """Artifact name -> the stage that writes it."""
    return {out: n.name for n in GRAPH for out in n.outputs}


def producer(artifact: str) -> str | None:
    """The stage that writes ``artifact`` (None for a name no stage writes)."""
    return producers().get(artifact)


def direct_upstream(name: str) -> tuple[str, ...]:
    """The stages whose outputs stage ``name`` reads, in run order."""
    made_by = producers()
    wanted = {made_by[a] for a in node(name).inputs if a in made_by}
    return tuple(s for s in stage_names() if s in wanted)


def upstream(name: str) -> tuple[str, ...]:
    """Stage ``name`` and every stage it depends on, in run order."""
    todo, seen = [name], set()
    while todo:
        s = todo.pop()
        if s not in seen:
            seen.add(s)
            todo.extend(direct_upstream(s))
    return tuple(s for s in stage_names() if s in seen)


def lineage_params(name: str) -> tuple[str, ...]:
    """Config keys the outputs of stage ``name`` depend on (its own and its upstream stages')."""
    keys = []
    for s in upstream(name):
        keys += [k for k in node(s).params if k not in keys]
    return tuple(keys)


def code_globs(name: str) -> tuple[str, ...]:
    """Source globs (relative to ``pipeline/``) the outputs of stage ``name`` depend on."""
    globs = []
    for s in upstream(name):
        globs += [g for g in node(s).code if g not in globs]
    return tuple(globs)


def make_file(artifact: str) -> str:
    """The path (relative to the run folder) that stands for ``artifact`` in the Makefile."""
    return FOLDER_FILES.get(artifact, artifact)


def make_prerequisites(name: str) -> tuple[str, ...]:
    """Run-folder files the Makefile target of stage ``name`` depends on: the stamp file
    (:func:`make_file` of the first output) of each stage whose outputs it reads."""
    return tuple(make_file(node(s).outputs[0]) for s in direct_upstream(name))
