"""Pipeline stages: each a function of (its inputs, its config section) -> outputs.

No stage reads or writes files itself; :mod:`pipeline.runner` does, through
:mod:`pipeline.artifacts`.
"""


class StageError(RuntimeError):
    """A stage cannot produce a meaningful result (the message says why and what to do)."""
