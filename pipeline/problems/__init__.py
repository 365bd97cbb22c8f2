"""The problems the pipeline can study (:class:`pipeline.problem.Problem` implementations), by config name.

A config names its problem with the top-level key ``problem`` (default
``isu-sine``, the paper's study). Each entry maps the name to the problem's
class as ``"module:Class"``; the module is imported only when the problem is
used. The class provides, as class attributes, the config sections the
problem adds (``SECTIONS``: name -> (section type, default)), the names of
its responses (``RESPONSE_NAMES``) and objectives (``OBJECTIVE_NAMES``), so a
config is validated before the problem is built; ``Class(config)`` builds it.
"""
from __future__ import annotations

import importlib

#: Problem name -> "module:Class".
PROBLEMS = {
    "isu-sine": "pipeline.problems.isu:IsuSine",
    "isu-terrain": "pipeline.problems.isu.terrain:IsuTerrain",
    "constr-mi": "pipeline.problems.analytic:MixedConstr",
}
DEFAULT_PROBLEM = "isu-sine"
#: Model commands the problems add to the ``isu`` command line: "module:function(subparsers)".
COMMANDS = ("pipeline.problems.isu.cli:add_commands",)


def problem_class(name: str):
    """The class of problem ``name``; ValueError naming the allowed names for an unknown one."""
    try:
        module, cls = PROBLEMS[name].split(":")
    except KeyError:
        raise ValueError(f"unknown problem {name!r}; allowed: {', '.join(PROBLEMS)}") from None
    return getattr(importlib.import_module(module), cls)


def problem_commands():
    """The functions that add the problems' model commands to the ``isu`` parser."""
    out = []
    for entry in COMMANDS:
        module, func = entry.split(":")
        out.append(getattr(importlib.import_module(module), func))
    return out


def problem_of(cfg):
    """The problem a validated config names, built from it."""
    return problem_class(cfg.problem)(cfg)
