"""Stage: the report of one run (figures, tables, Markdown and HTML), rendered by :mod:`pipeline.report`.

For the paper's study: its Figs. 7-15 and Tables 1-2 from the run's artifacts,
and every number the paper reports against ours; for any other problem the
generic report (:mod:`pipeline.report.generic`). The report reads and
renders; it runs no model. The runner reads the inputs and writes the
``report`` folder (:mod:`pipeline.artifacts`).
"""
from __future__ import annotations

from ..report import build_generic_report


def run(inputs, section, problem, manifest):
    """Figures, tables and the Markdown / HTML report of a finished run.

    Parameters
    ----------
    inputs : dict
        The run's artifacts by file name (the report node's inputs in
        :mod:`pipeline.graph`, the optional ``infill.parquet``,
        ``audit_front.csv`` and ``audit.json`` when current); see
        :func:`pipeline.problems.isu.report.build_report`.
    section : ReportSection
        ``figure_dpi``.
    problem : Problem
        Its own ``build_report`` when it has one (the paper's study), else the generic report;
        ``config`` the whole effective config.
    manifest : dict
        The run's manifest (``timings`` per stage [s], ``versions``, ...).

    Returns
    -------
    dict
        ``{"report": {file name: bytes (PNG) | str (Markdown, HTML) | DataFrame (CSV)}}``.
    """
    own = getattr(problem, "build_report", None)
    if own is not None:
        return {"report": own(inputs, manifest, section.figure_dpi)}
    return {"report": build_generic_report(inputs, manifest, problem, section.figure_dpi)}
