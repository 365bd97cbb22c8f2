"""The report of a run: what every report shares (:mod:`.common`, :mod:`.format`) and the report of any
problem from the protocol alone (:mod:`.generic`).

A problem with a report of its own gives it as ``build_report(inputs, manifest, figure_dpi)`` (the paper's
study: :mod:`pipeline.problems.isu.report`: its Figs. 7-15, Tables 1-2 and every number the paper reports
against ours); the report stage (:mod:`pipeline.stages.report`) calls that, else
:func:`build_generic_report`. A report reads the run's artifacts and renders; it runs no model and imports
no stage module.
"""
from .generic import build_generic_report

__all__ = ["build_generic_report"]
