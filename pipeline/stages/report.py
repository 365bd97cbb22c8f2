"""Stage: the report of one run (figures, tables, Markdown and HTML), rendered by :mod:`pipeline.report`.

For the paper's study: its Figs. 7-15 and Tables 1-2 from the run's artifacts,
and every number the paper reports against ours; for any other problem the
generic report (:mod:`pipeline.report.generic`). The report reads and
renders; it runs no model. The runner reads the inputs and writes the
``report`` folder (:mod:`pipeline.artifacts`).
"""
from __future__ import annotations

from ..report import BUILDERS


def run(inputs, section, problem, manifest):
    """Figures, tables and the Markdown / HTML report of a finished run.

    Parameters
    ----------
    inputs : dict
        The run's artifacts by file name (the report node's inputs in
        :mod:`pipeline.graph`, the optional ``infill.parquet``,
        ``audit_front.csv`` and ``audit.json`` when current); see
        :func:`pipeline.report.build_report`.
    section : ReportSection
        ``figure_dpi``.
    problem : Problem
        Its ``report_kind`` picks the report (:data:`pipeline.report.BUILDERS`: the paper's ISU report, or the
        generic one); ``config`` the whole effective config.
    manifest : dict
        The run's manifest (``timings`` per stage [s], ``versions``, ...).

    Returns
    -------
    dict
        ``{"report": {file name: bytes (PNG) | str (Markdown, HTML) | DataFrame (CSV)}}``.
    """
    build = BUILDERS[getattr(problem, "report_kind", "generic")]
    return {"report": build(inputs, manifest, problem, section.figure_dpi)}
