"""The Problem seam holds: outside the ISU's own code (its problem package and its model) no module of the
package names an ISU design variable, the crank length L2 or an ISU parameter.

Read with ``ast``: names, attributes, keyword arguments and string constants (f-strings included); docstrings
are prose and may explain what the ISU's problem does. The names come from the model itself, so a parameter
added there is checked too.
"""
import ast
import re
from pathlib import Path

from pipeline.model.parameters import DESIGN_VARIABLES, INTEGER_VARIABLES, ISUParameters

PIPELINE = Path(__file__).resolve().parents[2] / "pipeline"
#: The ISU's own code: its model and its problem package (the paper's report and numbers included).
ISU_CODE = ("model/", "problems/isu/")
#: ISU names: the continuous design variables, L2 and the parameters whose names cannot be a generic word
#: (single letters such as a, b, g are also ordinary variable names).
ISU_NAMES = ({v for v in DESIGN_VARIABLES if v not in INTEGER_VARIABLES} | {"L2"}
             | {f for f in ISUParameters.field_names() if "_" in f and f not in ("charge", "check_valve")})


def _docstrings(tree):
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                out.add(id(first.value))
    return out


def isu_names_in(source):
    """The ISU names a module's code uses."""
    tree = ast.parse(source)
    prose = _docstrings(tree)
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            found.add(node.id)
        elif isinstance(node, ast.Attribute):
            found.add(node.attr)
        elif isinstance(node, ast.keyword) and node.arg:
            found.add(node.arg)
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in prose:
            found.update(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", node.value))
    return found & ISU_NAMES


def test_the_check_sees_a_name_in_code_a_string_and_a_keyword_but_not_in_a_docstring():
    assert isu_names_in('"""L1 and L2 in prose."""\nx = 1\n') == set()
    assert isu_names_in("def f(d):\n    return d['Dz']\n") == {"Dz"}
    assert isu_names_in("g(L_JA=1)\n") == {"L_JA"}
    assert isu_names_in("y = obj.L2\n") == {"L2"}
    assert isu_names_in("s = f'{x} <= L3'\n") == {"L3"}


def test_nothing_outside_the_isu_code_names_an_isu_variable_or_parameter():
    offenders = {}
    for path in sorted(PIPELINE.rglob("*.py")):
        rel = path.relative_to(PIPELINE).as_posix()
        if rel.startswith(ISU_CODE):
            continue
        names = isu_names_in(path.read_text())
        if names:
            offenders[rel] = sorted(names)
    assert not offenders, f"ISU names outside pipeline/problems/isu and pipeline/model: {offenders}"
