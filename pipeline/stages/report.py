"""Stage: the report of one run (figures, tables, Markdown and HTML), rendered by :mod:`pipeline.report`.

Reproduces the paper's Figs. 7-15 and Tables 1-2 from the run's artifacts
and compares every number the paper reports with ours. The report reads and
renders; it runs no model. The runner reads the inputs and writes the
``report`` folder (:mod:`pipeline.artifacts`).
"""
from __future__ import annotations

from ..report import build_report


def run(inputs, section, ctx, manifest):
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
    ctx : ModelContext
        ``params``, ``study``, bounds; ``config`` the whole effective config.
    manifest : dict
        The run's manifest (``timings`` per stage [s], ``versions``, ...).

    Returns
    -------
    dict
        ``{"report": {file name: bytes (PNG) | str (Markdown, HTML) | DataFrame (CSV)}}``.
    """
    return {"report": build_report(inputs, manifest, ctx, section.figure_dpi)}
