"""The errors a stage reports as one line and exit code 2 (the CLI catches them; nothing is lost)."""


class StageError(RuntimeError):
    """A stage cannot produce a meaningful result (the message says why and what to do)."""
