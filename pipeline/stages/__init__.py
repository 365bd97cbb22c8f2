"""Pipeline stages: each a function of (its inputs, its config section) -> outputs.

Every stage module exposes ``run(inputs, section, problem, **resources) -> dict``
(the contract is in :mod:`pipeline.graph`, which declares each stage's
inputs, outputs and config keys). No stage reads or writes files itself;
:mod:`pipeline.runner` does, through :mod:`pipeline.artifacts`.
"""

from ..errors import StageError

__all__ = ["StageError"]
