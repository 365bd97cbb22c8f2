"""The trajectories stage: the runs the problem's own figures draw, before the report (which only reads).

The ISU's: the baseline's static curves and steady-state trajectories (paper
Figs. 7-12) and the chosen optimum's basins of attraction
(:mod:`pipeline.problems.isu.trajectories`). A problem without such figures
(no ``figure_runs``) gets empty tables and a record saying so. ``companion.csv``
is the problem's designs evaluated in its companion study too (the ISU's:
:mod:`pipeline.problems.isu.companion`).
"""
from __future__ import annotations

import pandas as pd


def run(inputs, section, problem):
    """Stage adapter (:mod:`pipeline.graph`): ``optimum.json`` (and, when there, the companion run's
    ``companion:optimum.json``) -> ``trajectories.parquet``, ``static_curves.parquet``, ``trajectories.json``,
    ``basins.parquet``, ``companion.csv``."""
    runs = getattr(problem, "figure_runs", None)
    if runs is not None:
        return runs(inputs, section)
    empty = pd.DataFrame()
    return {"trajectories.parquet": empty, "static_curves.parquet": empty, "basins.parquet": empty,
            "companion.csv": pd.DataFrame({"design": pd.Series(dtype=str)}),  # a CSV needs a header to be read
            "trajectories.json": {"runs": [], "note": f"problem {problem.name!r} draws no figure runs"}}
