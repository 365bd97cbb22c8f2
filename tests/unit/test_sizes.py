"""Modules and functions stay readable (issue 15): no module of the package over 400 lines, no function over
80 (a numba kernel's template included); a longer one is split by concept, not by joining lines."""
import ast
from pathlib import Path

PIPELINE = Path(__file__).resolve().parents[2] / "pipeline"
MAX_MODULE_LINES = 400
MAX_FUNCTION_LINES = 80


def _sources():
    return sorted(p for p in PIPELINE.rglob("*.py") if "__pycache__" not in p.parts)


def test_no_module_is_over_400_lines():
    long = {p.relative_to(PIPELINE).as_posix(): n for p in _sources()
            if (n := len(p.read_text().splitlines())) > MAX_MODULE_LINES}
    assert not long, f"modules over {MAX_MODULE_LINES} lines: {long}"


def test_no_function_is_over_80_lines():
    long = {}
    for p in _sources():
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION_LINES:
                    long[f"{p.relative_to(PIPELINE).as_posix()}:{node.name}"] = n
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines: {long}"
