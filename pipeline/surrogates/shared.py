"""Fits shared between metamodels within one stage call: :func:`shared_fits`.

The fit stage fits f1 and max_rms, both composed of the conditions' RMS, and
every per-condition model and classifier they have in common (the same
designs, values, labels and settings) is fitted once: inside a
:func:`shared_fits` context, :func:`shared` memoises the fit with
:func:`functools.lru_cache`, keyed by the arguments' content
(:func:`joblib.hash`: numpy arrays by dtype, shape and bytes), and the cache
is emptied when the outermost context closes. Outside the context every call
fits anew.
"""
from __future__ import annotations

import contextlib
import functools

import joblib

_DEPTH = 0  # open shared_fits() contexts


@contextlib.contextmanager
def shared_fits():
    """Within this context, fits of identical data and settings are done once (nested contexts share one)."""
    global _DEPTH
    _DEPTH += 1
    try:
        yield
    finally:
        _DEPTH -= 1
        if _DEPTH == 0:
            _fit_once.cache_clear()


class _Arguments:
    """A fit's arguments, hashable and compared by content (:func:`joblib.hash`)."""

    __slots__ = ("args", "digest", "fitted")

    def __init__(self, args):
        self.args = args
        self.digest = joblib.hash(args)
        self.fitted = False  # set when the cache missed and these arguments were fitted

    def __hash__(self):
        return hash(self.digest)

    def __eq__(self, other):
        return isinstance(other, _Arguments) and self.digest == other.digest


@functools.lru_cache(maxsize=None)
def _fit_once(fit, arguments):
    arguments.fitted = True
    return fit(*arguments.args)


def shared(fit, *args):
    """``(fit(*args), shared)``: inside :func:`shared_fits` an identical earlier call's result (``shared`` True)."""
    if not _DEPTH:
        return fit(*args), False
    arguments = _Arguments(args)
    out = _fit_once(fit, arguments)
    return out, not arguments.fitted  # (the cache's hit count also counts the fits nested inside a miss)
