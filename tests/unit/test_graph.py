"""The stage graph (pipeline/graph.py) is consistent, and the Makefile, the config, the CLI and the
artifacts' error messages agree with it, so the copies cannot drift.

Makefile mapping (pipeline.graph.make_file / make_prerequisites): a stage's file target is its first
output (a folder output by the file that stands for it), its file prerequisites are the targets of the
stages whose outputs it reads; a stage that reads no artifact depends on $(CONFIG) and $(PKG).
"""
import ast
import graphlib
import importlib
import re
from pathlib import Path

import pytest

from pipeline.problems import problem_of
from pipeline import artifacts, cli, config, graph
from pipeline.graph import GRAPH

ROOT = Path(__file__).resolve().parents[2]
PKG = ROOT / "pipeline"


def parse_makefile(path):
    """Rules of a Makefile: target -> (file prerequisites, recipe lines), and the comment line above each.

    Handles backslash continuations, skips variable assignments; order-only prerequisites (after ``|``)
    are dropped.
    """
    text = path.read_text().replace("\\\n", " ")
    rules, comments, last_comment, current = {}, {}, None, None
    for line in text.splitlines():
        if line.startswith("\t"):
            if current is not None:
                rules[current][1].append(line.strip())
            continue
        current = None
        m = re.match(r"^([^\s:=#][^:=]*?)\s*:(?!=)\s*(.*)$", line)
        if m and not re.match(r"^\S+\s*[:?+]?=", line):
            prereqs = m.group(2).split("|")[0].split()
            for target in m.group(1).split():
                rules[target] = (prereqs, [])
                comments[target] = last_comment
                current = target
        last_comment = line if line.startswith("## ") else None
    return rules, comments


RULES, COMMENTS = parse_makefile(ROOT / "Makefile")


def test_graph_is_in_topological_order_and_every_artifact_has_one_writer():
    written = [out for n in GRAPH for out in n.outputs]
    assert len(written) == len(set(written)), "an artifact is written by two stages"
    assert len({n.name for n in GRAPH}) == len(GRAPH)
    seen = set()
    for n in GRAPH:
        for name in n.inputs:
            assert name in written, f"{n.name} reads {name}, which no stage writes"
            assert name in seen, f"{n.name} reads {name} before the stage that writes it"
        for name in n.optional:
            assert name in seen, f"{n.name} reads {name} (optional) before the stage that writes it"
        assert n.outputs, f"{n.name} writes nothing"
        seen.update(n.outputs)


def test_run_order_is_derived_from_the_inputs_and_outputs():
    """graphlib orders the nodes from what they read and write, whatever order they are declared in; ties keep
    the declaration's order (the study's order, by hand: the audit, on demand, just before the report)."""
    assert graph.stage_names() == ("sample", "simulate", "fit", "optimize", "refine", "sensitivity", "verify",
                                   "trajectories", "audit", "report")
    backwards = graph.run_order(reversed(GRAPH))
    assert {n.name for n in backwards} == set(graph.stage_names())
    seen = set()
    for n in backwards:
        assert set(n.inputs) | set(n.optional) <= seen, f"{n.name} before a writer of its inputs"
        seen.update(n.outputs)
    assert [n.name for n in backwards][:3] == ["audit", "sample", "simulate"]  # ties now go the other way
    a = graph.Node("a", "m:f", inputs=("b.csv",), outputs=("a.csv",), params=(), code=())
    b = graph.Node("b", "m:f", inputs=("a.csv",), outputs=("b.csv",), params=(), code=())
    with pytest.raises(graphlib.CycleError):
        graph.run_order([a, b])


def test_upstream_and_lineage_follow_the_inputs():
    assert graph.upstream("sample") == ("sample",)
    assert graph.upstream("verify") == ("sample", "simulate", "fit", "optimize", "refine", "verify")
    assert "sensitivity" not in graph.upstream("optimize")
    assert graph.upstream("trajectories") == ("sample", "simulate", "fit", "optimize", "refine", "trajectories")  # basins of the optimum
    assert graph.upstream("report") == graph.default_stages()  # the audit is an optional input only
    assert graph.lineage_params("fit")[-1] == "fit" and "sensitivity" not in graph.lineage_params("optimize")
    assert graph.producer("responses.parquet") == "simulate" and graph.producer("nothing.csv") is None


def _config_key_exists(key):
    model = config.config_model("isu-sine")
    for part in key.split("."):
        field = model.model_fields.get(part)
        if field is None:
            return False
        model = field.annotation
    return True


def _isu(keys, kind):
    """The graph's placeholders (``@space``, ``@code`` ...) as the paper's problem expands them."""
    from pipeline.problems import problem_class

    cls = problem_class("isu-sine")
    own = cls.CODE if kind == "code" else None
    return [k for key in keys for k in ((own if kind == "code" else cls.LINEAGE[key]) if key.startswith("@")
                                        else (key,))]


@pytest.mark.parametrize("node", GRAPH, ids=lambda n: n.name)
def test_node_names_real_config_keys_code_and_function(node):
    for key in _isu(node.params, "params"):
        assert _config_key_exists(key), f"{node.name}: params names {key!r}, not a config key"
    assert _config_key_exists(node.section_name)
    for pattern in _isu(node.code, "code"):
        assert any(p.is_file() for p in PKG.glob(pattern)), f"{node.name}: code glob {pattern!r} matches no file"
    module, func = node.func.split(":")
    assert callable(getattr(importlib.import_module(module), func))
    assert set(node.resources) <= {"store", "round_stores", "manifest"}


def _package_imports(path):
    """Modules of the package that a source file imports (absolute and relative), as paths under pipeline/."""
    here = path.relative_to(PKG).parent.parts
    found = set()
    for stmt in ast.walk(ast.parse(path.read_text())):
        if isinstance(stmt, ast.ImportFrom) and stmt.level:
            base = list(here[:len(here) - stmt.level + 1]) + (stmt.module.split(".") if stmt.module else [])
            names = [base + [a.name] for a in stmt.names] if not stmt.module else [base]
        elif isinstance(stmt, ast.ImportFrom) and (stmt.module or "").startswith("pipeline."):
            names = [stmt.module.split(".")[1:]]
        else:
            continue
        for parts in names:
            for candidate in (PKG.joinpath(*parts).with_suffix(".py"), PKG.joinpath(*parts, "__init__.py")):
                if candidate.is_file():
                    found.add(candidate)
    return found


@pytest.mark.parametrize("node", GRAPH, ids=lambda n: n.name)
def test_code_digest_covers_what_the_stage_module_imports(node):
    """The drift of issue 7 (sample calls model/study.py, its digest left it out) cannot come back."""
    covered = {p for pattern in _isu(graph.code_globs(node.name), "code") for p in PKG.glob(pattern)}
    module = PKG.joinpath(*node.func.split(":")[0].split(".")[1:]).with_suffix(".py")
    assert module in covered
    ignored = {PKG / "stages" / "__init__.py", PKG / "errors.py"}  # StageError only
    missing = sorted(str(p.relative_to(PKG)) for p in _package_imports(module) - covered - ignored)
    assert not missing, f"{node.name} imports {missing}, which its code digest does not cover"


def test_makefile_has_one_rule_per_stage_matching_the_graph():
    for n in GRAPH:
        target = f"$(DATA)/{graph.make_file(n.outputs[0])}"
        assert target in RULES, f"Makefile lacks the rule {target} of stage {n.name}"
        prereqs, recipe = RULES[target]
        files = {p for p in prereqs if p.startswith("$(DATA)/")}
        assert files == {f"$(DATA)/{f}" for f in graph.make_prerequisites(n.name)}, n.name
        if not n.inputs:
            assert {"$(CONFIG)", "$(PKG)"} <= set(prereqs), n.name
        assert any(f"$(call STAGE,{n.name})" in line for line in recipe), recipe
        # the phony target, documented for `make help`
        assert RULES[n.name][0] == [target], n.name
        assert (COMMENTS[n.name] or "").startswith(f"## {n.name}:"), f"no `## {n.name}:` comment above it"
    stage_files = {t for t in RULES if t.startswith("$(DATA)/")}
    assert stage_files == {f"$(DATA)/{graph.make_file(n.outputs[0])}" for n in GRAPH}
    assert set(graph.stage_names()) <= set(RULES[".PHONY"][0])
    # `make all` is `isu run`: the graph's default stages in one process (runner.run_all)
    assert any(line.strip().startswith("$(ISU) run --config $(CONFIG)") for line in RULES["all"][1]), RULES["all"]


def test_on_demand_stages_stay_out_of_run_and_all():
    """The audit costs thousands of designs: `isu run` / `make all` never run it, nothing requires its outputs."""
    on_demand = [n for n in GRAPH if n.on_demand]
    assert [n.name for n in on_demand] == ["audit"]
    assert "audit" in graph.stage_names() and "audit" not in graph.default_stages()
    required = {name for n in GRAPH for name in n.inputs}
    for n in on_demand:
        assert not required & set(n.outputs), f"a stage requires an output of the on-demand {n.name}"
        assert n.name not in graph.upstream("report")
    assert set(graph.node("audit").outputs) <= set(graph.node("report").optional)
    assert "$(AUDITED)" in RULES[f"$(DATA)/{graph.make_file('report')}"][0]  # make reruns the report after it


def test_makefile_keeps_its_documented_entry_points():
    for target in ("help", "all", "test", "test-slow", "benchmark"):
        assert target in RULES and (COMMENTS[target] or "").startswith(f"## {target}:")
    assert ".DEFAULT_GOAL := help" in (ROOT / "Makefile").read_text()


def test_everything_derived_agrees_with_the_graph():
    assert config.STAGES == graph.default_stages()
    assert set(config.LINEAGE) == set(graph.stage_names())
    assert artifacts.PRODUCER == graph.producers()
    sub = next(a for a in cli.build_parser()._actions if a.dest == "command")
    assert set(graph.stage_names()) | {"run"} <= set(sub.choices)


def test_a_stage_must_return_exactly_its_declared_outputs(tmp_path):
    from dataclasses import replace

    from pipeline.artifacts import RunFolder
    from pipeline.runner import call_stage
    from pipeline.stages import StageError

    cfg = config.parse_config({"run": {"name": "t", "data_dir": str(tmp_path)}, "sample": {"n_samples": 4}})
    node = replace(graph.node("sample"), outputs=("samples.parquet", "extra.csv"))
    with pytest.raises(StageError, match=r"stage sample returned \['samples.parquet'\].*missing \['extra.csv'\]"):
        call_stage(node, cfg, RunFolder(cfg), problem_of(cfg))


def test_run_all_waits_for_the_writers_of_a_stages_inputs_and_runs_the_tail_side_by_side():
    """`isu run` starts a stage once the stages writing its inputs are done; after refine three are independent."""
    from pipeline.runner import stage_dependencies

    needs = stage_dependencies()
    order = list(graph.default_stages())
    for stage, deps in needs.items():
        assert all(order.index(d) < order.index(stage) for d in deps), stage
        for name in graph.node(stage).inputs:  # every input's writer (a default stage) is waited for
            writer = next(n.name for n in GRAPH if name in n.outputs)
            assert writer in deps or writer not in order
    tail = {"sensitivity", "verify", "trajectories"}
    assert all(needs[s] & tail == set() for s in tail) and all("refine" in needs[s] for s in tail)
    assert tail <= needs["report"]
