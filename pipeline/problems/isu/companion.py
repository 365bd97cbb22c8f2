"""Both ISU studies side by side: the reference designs and the recommendations in the sinusoid study
(paper Section 4, MODEL.md 7) and in the terrain study (MODEL.md 9).

The two studies share the design space and the model; they differ in the road
and in how the ride is rated. A recommendation of one is only as good as its
number in the other, so the trajectories stage of either study evaluates, on
the full model, the baseline, the paper's optimum, its own recommendation and
(when the companion run ``run.companion`` has one, e.g. ``data/terrain`` for the
paper's study) the other study's recommendation, in both studies. Each study is
evaluated under this run's config: its ``model`` and ``design_space``, the
sinusoid's ``study`` section and the terrain's ``terrain`` section (the
defaults of :class:`~.config.StudySection` and :class:`~.config.TerrainSection`,
MODEL.md 7 and 9, when the config has none). The report of either study shows
the table (``companion.csv``).
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pandas as pd

from ...model.parameters import DESIGN_VARIABLES
from .config import StudySection, TerrainSection
from .trajectories import optimum_design

#: The two studies: column prefix -> (problem name, the words of the report).
STUDIES = {"sinusoid": ("isu-sine", "the sinusoid study"), "terrain": ("isu-terrain", "the terrain study")}
#: Per study, the columns of ``companion.csv`` after the prefix.
STUDY_COLUMNS = ("f1", "f2", "feasible", "status", "message")
COLUMNS = ("design", "label", *DESIGN_VARIABLES, *(f"{p}_{c}" for p in STUDIES for c in STUDY_COLUMNS), "source")


def _studies(cfg):
    """Both studies' problems under this run's model, design space and study sections."""
    from . import IsuSine
    from .terrain import IsuTerrain

    shared = SimpleNamespace(model=cfg.model, design_space=cfg.design_space,
                             study=getattr(cfg, "study", None) or StudySection(),
                             terrain=getattr(cfg, "terrain", None) or TerrainSection())
    return {"sinusoid": IsuSine(shared), "terrain": IsuTerrain(shared)}


def _own_and_other(problem):
    """The column prefixes of this run's study and of its companion's."""
    own = next(p for p, (name, _) in STUDIES.items() if name == problem.name)
    return own, next(p for p in STUDIES if p != own)


def designs_to_compare(problem, optimum, companion_optimum=None):
    """The rows of the table before evaluation: design key, label, the design, its source.

    Parameters
    ----------
    problem : IsuSine or IsuTerrain
        ``references`` (baseline, the paper's optimum), ``reference_labels``, ``name``, ``config``.
    optimum : dict
        This run's ``optimum.json``.
    companion_optimum : dict or None
        The companion run's ``optimum.json`` (None: there is none).
    """
    own, other = _own_and_other(problem)
    run = problem.config.run
    rows = [(key, problem.reference_labels.get(key, key), dict(d), "reference design")
            for key, d in problem.references.items()]
    rows.append((f"{own}_recommendation", f"{STUDIES[own][1]}'s recommendation",
                 optimum_design(optimum), f"{run.data_dir}/{run.name}/optimum.json"))
    if companion_optimum is not None:
        source = f"{run.data_dir}/{run.companion}/optimum.json"
        rows.append((f"{other}_recommendation", f"{STUDIES[other][1]}'s recommendation",
                     optimum_design(companion_optimum, source), source))
    return rows


def both_studies(problem, optimum, companion_optimum=None):
    """``companion.csv``: every design of :func:`designs_to_compare` on the full model in both studies.

    Returns
    -------
    DataFrame
        :data:`COLUMNS`: ``design`` (key), ``label``, the design (n an integer), per study
        (``sinusoid_``, ``terrain_``) f1 [m/s^2], f2 [N], feasible, status and message of its full-model
        evaluation (a design the model cannot run is status "failed" with its reason, never a bare NaN), and
        ``source`` (where the design comes from).
    """
    rows = designs_to_compare(problem, optimum, companion_optimum)
    X = np.array([[r[2][k] for k in DESIGN_VARIABLES] for r in rows], dtype=float)
    X[:, DESIGN_VARIABLES.index("n")] = np.round(X[:, DESIGN_VARIABLES.index("n")])
    table = pd.DataFrame({"design": [r[0] for r in rows], "label": [r[1] for r in rows]})
    for j, k in enumerate(DESIGN_VARIABLES):
        table[k] = X[:, j].astype(np.int64) if k == "n" else X[:, j]
    ids = np.arange(len(rows), dtype=np.int64)
    for prefix, study in _studies(problem.config).items():
        resp = study.evaluate(X, ids).responses.sort_values("sample_id").reset_index(drop=True)
        for c in STUDY_COLUMNS:
            table[f"{prefix}_{c}"] = resp[c].to_numpy()
    table["source"] = [r[3] for r in rows]
    return table[list(COLUMNS)]


def _cell(row, prefix, column):
    return "failed" if row[f"{prefix}_status"] != "ok" else float(row[f"{prefix}_{column}"])


def display_table(table):
    """``companion.csv`` for the reports: per design its variables (Dz, Dd in mm) and both studies' f1 / f2 on
    the full model, marked when infeasible in a study; a failed evaluation reads "failed" (its message is
    in ``companion.csv``)."""
    rows = []
    for _, r in table.iterrows():
        marks = [STUDIES[p][1].removeprefix("the ") for p in STUDIES if not bool(r[f"{p}_feasible"])]
        rows.append({"design": r["label"], "L1 [m]": r["L1"], "L3 [m]": r["L3"], "Dz [mm]": 1e3 * r["Dz"],
                     "Dd [mm]": 1e3 * r["Dd"], "n": int(r["n"]),
                     "sinusoid f1 [m/s^2]": _cell(r, "sinusoid", "f1"), "sinusoid f2 [N]": _cell(r, "sinusoid", "f2"),
                     "terrain f1 [m/s^2]": _cell(r, "terrain", "f1"), "terrain f2 [N]": _cell(r, "terrain", "f2"),
                     "infeasible in": ", ".join(marks)})
    return pd.DataFrame(rows)


def missing_note(problem, table):
    """A sentence when the companion study's recommendation is not in the table (None when it is or the run
    names no companion)."""
    _, other = _own_and_other(problem)
    run = problem.config.run
    if f"{other}_recommendation" in set(table["design"]):
        return None
    if not run.companion:
        return (f"{STUDIES[other][1].capitalize()}'s recommendation is not shown: this config names no companion "
                "run (`run.companion`).")
    return (f"{STUDIES[other][1].capitalize()}'s recommendation is not shown: `{run.data_dir}/{run.companion}` has "
            "no whole optimum.json yet; run that study, then this one's trajectories and report again "
            "(`make all` reruns them).")
