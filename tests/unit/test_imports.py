"""No stage imports another stage, and the report package imports no stage (STYLE.md: the tools several
stages share live in packages of their own, pipeline/moo and pipeline/report).

Read from the sources with ``ast`` (every import statement, at module level or inside a function), so
the test needs nothing importable. A module ``pipeline/stages/<stage>_<part>.py`` belongs to the stage
``<stage>`` (refine_plan, refine_record: refine's), and may import its own stage's modules.
"""
import ast
from pathlib import Path

import pytest

from pipeline import graph

PIPELINE = Path(__file__).resolve().parents[2] / "pipeline"
STAGES = PIPELINE / "stages"
REPORT = PIPELINE / "report"

#: (importing module, imported stage module) pairs allowed (none: a stage that needs another stage's code means that code belongs in a package of its own).
ALLOWED: set = set()  # none left: the stages share pipeline/moo, pipeline/evaluation.py and the problem


def imported_modules(source, module):
    """Dotted names of the modules ``source`` imports (relative imports resolved against ``module``,
    ``from package import name`` as ``package.name`` too, since the name may be a module)."""
    package = module.split(".")[:-1]
    out = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = package[:len(package) - node.level + 1] if node.level else []
            target = ".".join(base + (node.module.split(".") if node.module else []))
            out.add(target)
            out.update(f"{target}.{alias.name}" for alias in node.names)
    return out


def stage_of(name):
    """The stage a module of pipeline/stages belongs to (its name, or the stage its name starts with)."""
    stages = graph.stage_names()
    if name in stages:
        return name
    owners = [s for s in stages if name.startswith(s + "_")]
    assert owners, f"pipeline/stages/{name}.py belongs to no stage of pipeline/graph.py: name it <stage>_<part>.py"
    return max(owners, key=len)


def stage_modules():
    return sorted(p.stem for p in STAGES.glob("*.py") if p.stem != "__init__")


def stage_imports():
    """(importing module, imported stage module) for every import between modules of pipeline/stages."""
    modules = set(stage_modules())
    pairs = set()
    for name in modules:
        for target in imported_modules((STAGES / f"{name}.py").read_text(), f"pipeline.stages.{name}"):
            parts = target.split(".")
            if parts[:2] == ["pipeline", "stages"] and len(parts) > 2 and parts[2] in modules:
                pairs.add((name, parts[2]))
    return pairs


def test_the_import_reader_resolves_relative_and_absolute_imports():
    src = "from .optimize import front_rows\nfrom . import StageError, simulate\nfrom ..moo import hypervolume\n" \
          "def f():\n    import pipeline.stages.fit\n"
    got = imported_modules(src, "pipeline.stages.refine")
    assert {"pipeline.stages.optimize", "pipeline.stages.simulate", "pipeline.moo", "pipeline.stages.fit"} <= got
    assert imported_modules("from ..stages import audit\n", "pipeline.report.tables") >= {"pipeline.stages.audit"}


def test_no_stage_imports_another_stage():
    wrong = sorted(f"pipeline/stages/{a}.py imports pipeline.stages.{b}" for a, b in stage_imports()
                   if stage_of(a) != stage_of(b) and (a, b) not in ALLOWED)
    assert not wrong, ("a stage imports another stage; move what they share to a package of its own "
                       "(pipeline/moo, pipeline/report, a module of pipeline/): " + "; ".join(wrong))


def test_the_allowlist_holds_only_imports_that_remain():
    stale = sorted(ALLOWED - stage_imports())
    assert not stale, f"these imports are gone: remove them from ALLOWED: {stale}"


REPORTS = [*sorted(REPORT.glob("*.py")), *sorted((PIPELINE / "problems" / "isu" / "report").glob("*.py"))]


@pytest.mark.parametrize("path", REPORTS, ids=lambda p: p.relative_to(PIPELINE).as_posix())
def test_the_report_packages_import_no_stage(path):
    module = ".".join(("pipeline", *path.relative_to(PIPELINE).with_suffix("").parts))
    targets = imported_modules(path.read_text(), module)
    wrong = sorted(t for t in targets if t == "pipeline.stages" or t.startswith("pipeline.stages."))
    assert not wrong, f"{module} imports {wrong}: the report reads artifacts, not stages"


def test_the_report_stage_is_one_thin_module():
    assert not list(STAGES.glob("report_*.py")), "the report's modules live in pipeline/report/"
    assert "pipeline.report" in imported_modules((STAGES / "report.py").read_text(), "pipeline.stages.report")
    assert len((STAGES / "report.py").read_text().splitlines()) < 60
