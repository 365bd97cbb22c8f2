"""The report of a run: figures, tables, the comparison with the paper and the Markdown / HTML documents.

It reads the run's artifacts (as the report stage passes them in) and
renders; it runs no model and imports no stage module. :func:`build_report`
is what the report stage (:mod:`pipeline.stages.report`) calls.

Modules: :mod:`.build` (the report's figures and tables, assembled),
:mod:`.render` (captions, the templates' context, Jinja2), :mod:`.tables`
(the tables), :mod:`.figures` (Figs. 13-15 and the fronts),
:mod:`.model_figures` (the baseline's Figs. 7-12 and the basins),
:mod:`.compare` (ours against the paper), :mod:`.audit` (the verified front
against the audit's), :mod:`.format` (number formats and table views);
:mod:`.generic`: the report of any other problem, from the protocol alone.
"""
from .build import build_report
from .generic import build_generic_report

#: The report a problem gets by its ``report_kind`` (default ``generic``: what the protocol alone gives).
BUILDERS = {"isu": build_report, "generic": build_generic_report}

__all__ = ["BUILDERS", "build_report", "build_generic_report"]
