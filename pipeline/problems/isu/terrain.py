"""The terrain study as a problem: the ISU on ISO 8608 random roads, rated by ISO 2631-1 (MODEL.md section 9).

The same design space as the paper's study (L1, L3, Dz, Dd [m], n), the same
installation limit on the crank length L2 (exact, a closed form of L1), the
conditions of the ``terrain`` config section (one ISO 8608 class, temperatures
x speeds, each condition run on S seeded roads and pooled over them), the
objectives of MODEL.md 9:

- f1 = mu + lambda sigma of a_w (the ISO 2631-1 Wk-weighted RMS of the body
  acceleration) over the conditions;
- f2 = the peak |F_cs| over every condition and road;

and its constraints: 0.13 <= L2 <= 0.19 m and no failed run (a failed design
has status "failed" and is left out of the fits, as in the sinusoid study).
MODEL.md 9 gives no limit on a response, so the problem has no modelled limit.

The composition is kept: f1 is a closed form of the per-condition a_w
(``aw_<label>`` columns), f2 the maximum of the per-condition side force
(``side_<label>``), so ``gp_composed`` fits one Kriging per condition and
composes them, as for the sinusoid. The per-condition regime labels are
``stop_<label>`` (some road of the condition drives the wheel onto a travel
stop): on a random road a design that rides its stops reads like a chaotic
window (MODEL.md 9), the same split the sinusoid study's regime metamodels make.

Beside the objectives, not optimised, the verify stage reports each verified
design's ride-limiting speed (``ride_limit_m_s``, ``ride_limit_note``), and the
trajectories stage runs a_w against speed of the baseline, the paper's optimum
and the recommendation for the report's terrain figures
(:mod:`.terrain_figures`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from ...model.parameters import BASELINE_DESIGN, PAPER_OPTIMUM_DESIGN
from ...model.study import crank_length_of
from ...problem import Composition, DesignSpace, Evaluation, Limit, Response, Variable
from .config import DesignSpaceSection, ModelSection, StudySection, TerrainSection
from .features import orifice_features

#: Variable -> (unit, display label, factor to the label's unit), as the sinusoid problem's.
_DISPLAY = {"L1": ("m", "L1 [m]", 1.0), "L3": ("m", "L3 [m]", 1.0), "Dz": ("m", "Dz [mm]", 1e3),
            "Dd": ("m", "Dd [mm]", 1e3), "n": ("-", "n [-]", 1.0)}

OBJECTIVES = (
    Response("f1", "m/s^2", "f1 = mu_aw + lambda sigma_aw", r"$f_1 = \mu_{a_w} + \lambda\,\sigma_{a_w}$ [m/s$^2$]",
             "robust ride comfort: mean plus lambda deviations of the ISO 2631-1 weighted RMS acceleration a_w "
             "over the terrain conditions"),
    Response("f2", "N", "f2 = max |F_cs|", r"$f_2 = \max|F_{cs}|$ [N]",
             "largest side force on the cylinder wall over every condition and road"),
)
#: Per-condition columns of the responses table: prefix + the condition's label (``aw_T20_v5``).
CONDITION_PREFIXES = ("aw_", "aw_stderr_", "side_", "stop_", "vdv_", "rms_")
#: Columns of the details table (one row per design x condition x road).
DETAIL_COLUMNS = ["sample_id", "condition_id", "road_id", "temperature_C", "speed_m_s", "road_class", "seed",
                  "rms_acceleration", "weighted_rms_acceleration", "vdv", "peak_acceleration", "max_side_force",
                  "travel_min", "travel_max", "stop_penetration", "stop_time_share",
                  "status", "status_code", "reason", "message"]


@dataclass(frozen=True)
class TerrainFormula:
    """f1 (mu + lambda sigma) or f2 (max) of per-condition values (picklable, for stored metamodels)."""

    response: str
    robustness_weight: float
    ddof: int

    def __call__(self, values):
        v = np.atleast_2d(np.asarray(values, dtype=float))
        if self.response == "f1":
            return v.mean(axis=1) + self.robustness_weight * v.std(axis=1, ddof=self.ddof)
        return v.max(axis=1)


class IsuTerrain:
    """The ISU terrain study of MODEL.md section 9 (:class:`pipeline.problem.Problem`).

    Attributes beyond the protocol: ``config``, ``params``
    (:class:`~pipeline.model.parameters.ISUParameters`), ``eos``, ``settings``
    (:class:`~pipeline.model.terrain.TerrainStudySettings`), ``numerics``
    (:class:`~pipeline.model.terrain.TerrainSettings`), ``lower`` / ``upper``.
    """

    name = "isu-terrain"
    #: Config sections: the model and the design space as the sinusoid study's, the terrain study; ``study``
    #: for the companion table's sinusoid study (:mod:`.companion`) and ``isu evaluate --frequency``.
    SECTIONS = {"model": (ModelSection, ModelSection()), "design_space": (DesignSpaceSection, DesignSpaceSection()),
                "terrain": (TerrainSection, TerrainSection()), "study": (StudySection, StudySection())}
    #: The config keys behind the graph's placeholders: L2 reads the parameters; the full model the
    #: model and the terrain study; the figure runs (a_w against speed, the ride-limit grid) the terrain section.
    LINEAGE = {"@space": ("design_space", "model.parameters", "terrain.L2_min_m", "terrain.L2_max_m"),
               "@model": ("model", "terrain"), "@figures": ("terrain", "study", "run.companion")}
    #: Its own sources; ``__init__``, ``frames`` and ``companion``: the sinusoid study of the companion table.
    CODE = ("model/**/*.py", "problems/isu/terrain*.py", "problems/isu/config.py", "problems/isu/__init__.py",
            "problems/isu/frames.py", "problems/isu/companion.py")
    REPORT_CODE = ("problems/isu/report/terrain.py", "problems/isu/terrain_figures.py")
    RESPONSE_NAMES = tuple(o.name for o in OBJECTIVES)
    OBJECTIVE_NAMES = tuple(o.name for o in OBJECTIVES)
    regime_prefix = "stop_"
    regime_column = "stop_contact"
    regime_word = "stop"
    #: The verify stage's columns beyond the responses: the ride-limiting speed (MODEL.md 9, not optimised).
    verify_columns = ("ride_limit_m_s", "ride_limit_note")

    def __init__(self, cfg):
        self.config = cfg
        self.params = cfg.model.isu_parameters()
        self.eos = cfg.model.eos
        self.settings = cfg.terrain.settings()
        self.numerics = cfg.terrain.numerics()
        ds = cfg.design_space
        self.space = DesignSpace([Variable(k, *getattr(ds, k), unit=u, integer=(k == "n"), label=lab, scale=f)
                                  for k, (u, lab, f) in _DISPLAY.items()])
        self.lower, self.upper = self.space.lower, self.space.upper
        self.features = orifice_features(self.space)  # the same damper: n and Dz only as n Dz^2 (MODEL.md Eq. 31)
        self.objectives = OBJECTIVES
        self.responses = OBJECTIVES
        s = self.settings
        self.limits = (Limit("L2", s.L2_min, s.L2_max, unit="m", exact=True, method="crank_length_of",
                             description="the crank length (installation), a closed form of L1"),)
        self.derived_names = ("L2",)
        self.references = {"baseline": dict(BASELINE_DESIGN), "paper_optimum": dict(PAPER_OPTIMUM_DESIGN)}
        self.reference_labels = {"baseline": "the baseline", "paper_optimum": "the paper's optimum"}

    def derived(self, X):
        return {"L2": crank_length_of(np.atleast_2d(np.asarray(X, dtype=float)), self.params)}

    def condition_labels(self):
        """Column names of the per-condition a_w, e.g. ``aw_T20_v5`` (temperature-major, as the conditions)."""
        return [f"aw_T{c.temperature_C:g}_v{c.speed_m_s:g}" for c in self.settings.conditions]

    def condition_suffixes(self):
        """The conditions' labels without the quantity prefix (``T20_v5``)."""
        return [label.removeprefix("aw_") for label in self.condition_labels()]

    def composition(self, response):
        """f1 of the per-condition a_w (mu + lambda sigma), f2 of the per-condition peak side force (max)."""
        prefix = {"f1": "aw_", "f2": "side_"}.get(response)
        if prefix is None:
            return None
        ddof = 0 if self.settings.deviation == "population" else 1
        return Composition(response, prefix, TerrainFormula(response, self.settings.robustness_weight, ddof))

    def evaluate(self, X, sample_ids, verify=False):
        """The terrain study on the full model; ``verify`` adds each design's ride-limiting speed."""
        from ...model.terrain import evaluate_terrain

        X = np.atleast_2d(np.asarray(X, dtype=float))
        result = evaluate_terrain(X, self.settings, self.params, terrain=self.numerics, eos=self.eos)
        details, resp = terrain_frames(result, self, sample_ids)
        if verify:
            resp = self._with_ride_limit(X, resp)
        return Evaluation(resp, details)

    def _with_ride_limit(self, X, resp):
        from ...model.terrain import ride_limit

        lim = ride_limit(X, self.settings, self.params, terrain=self.numerics, eos=self.eos)
        resp = resp.copy()
        resp["ride_limit_m_s"] = np.array([np.nan if v is None else v for v in lim.speed_limit], dtype=float)
        resp["ride_limit_note"] = [str(m) for m in lim.note]
        return resp

    def figure_runs(self, inputs, section):
        """The trajectories stage's runs: a_w against speed of the reference designs and the recommendation
        (:func:`.terrain_figures.figure_runs`), and both studies' table (:func:`.companion.both_studies`)."""
        from .companion import both_studies
        from .terrain_figures import figure_runs

        return {**figure_runs(inputs, self),
                "companion.csv": both_studies(self, inputs["optimum.json"], inputs.get("companion:optimum.json"))}

    @property
    def report_captions(self):
        """Captions of :meth:`report_figures`' figures: file name -> text."""
        from .terrain_figures import CAPTIONS

        return CAPTIONS

    def build_report(self, inputs, manifest, figure_dpi):
        """The terrain study's report (:func:`pipeline.problems.isu.report.terrain.build_terrain_report`)."""
        from .report.terrain import build_terrain_report

        return build_terrain_report(inputs, manifest, self, figure_dpi)

    def report_figures(self, inputs):
        """The report's terrain figures: file name -> matplotlib Figure (:func:`.terrain_figures.report_figures`)."""
        from .terrain_figures import report_figures

        return report_figures(inputs, self)


def terrain_frames(result, problem, sample_ids):
    """The details table (one row per design x condition x road) and the responses table of a
    :class:`~pipeline.model.terrain.TerrainStudyResult`.

    Returns
    -------
    details : DataFrame
        :data:`DETAIL_COLUMNS`, sorted by sample_id, condition_id, road_id; a failed run has NaN figures,
        ``status`` "failed", its ``status_code``, ``reason`` (the code's name) and ``message``.
    responses : DataFrame
        One row per design: ``sample_id``, the design, L2, status, reason (the first failed run's, "" when
        ok), message, f1 [m/s^2], f2 [N], per condition (labels as ``T20_v5``) ``aw_*`` (a_w pooled over the
        roads [m/s^2]), ``aw_stderr_*`` (its standard error across the roads), ``side_*`` (peak |F_cs| [N]),
        ``stop_*`` (some road drives the wheel onto a stop), ``vdv_*`` [m/s^1.75], ``rms_*`` (unweighted
        RMS [m/s^2]); feasible, stop_contact (a stop in some condition), n_failed (failed conditions).
    """
    conds, seeds = result.conditions, problem.settings.seeds
    n, nc, S = len(result.designs), len(conds), len(seeds)
    ids = np.asarray(sample_ids, dtype=np.int64)
    runs = result.runs
    k = np.arange(n * nc * S)
    j = (k // S) % nc
    details = pd.DataFrame({
        "sample_id": ids[k // (nc * S)], "condition_id": j.astype(np.int64), "road_id": (k % S).astype(np.int64),
        "temperature_C": np.array([c.temperature_C for c in conds], dtype=float)[j],
        "speed_m_s": np.array([c.speed_m_s for c in conds], dtype=float)[j],
        "road_class": np.array([c.road_class for c in conds], dtype=object)[j].astype(str),
        "seed": np.tile(np.asarray(seeds, dtype=np.int64), n * nc),
        **{name: getattr(runs, name).astype(float) for name in DETAIL_COLUMNS[7:16]},
        "status": runs.status.astype(str), "status_code": runs.status_code.astype(np.int64),
        "reason": runs.reason.astype(str), "message": runs.message.astype(str),
    }, columns=DETAIL_COLUMNS)

    fig = result.figures
    resp = problem.space.frame(result.designs)
    resp.insert(0, "sample_id", ids)
    resp["L2"] = result.L2
    resp["status"] = result.status.astype(str)
    failed_run = (runs.status != "ok").reshape(n, nc * S)
    first = np.argmax(failed_run, axis=1)
    reason = runs.reason.reshape(n, nc * S)[np.arange(n), first]
    resp["reason"] = np.where(failed_run.any(axis=1), reason, "").astype(str)
    resp["message"] = result.message.astype(str)
    resp["f1"] = result.f1
    resp["f2"] = result.f2
    per_condition = {"aw_": fig.weighted_rms_acceleration, "aw_stderr_": fig.weighted_rms_stderr,
                     "side_": fig.max_side_force, "stop_": np.nan_to_num(fig.stop_penetration) > 0,
                     "vdv_": fig.vdv, "rms_": fig.rms_acceleration}
    for prefix in CONDITION_PREFIXES:
        values = np.asarray(per_condition[prefix]).reshape(n, nc)
        for jj, suffix in enumerate(problem.condition_suffixes()):
            resp[prefix + suffix] = values[:, jj]
    resp["feasible"] = result.feasible.astype(bool)
    resp["stop_contact"] = (np.nan_to_num(fig.stop_penetration.reshape(n, nc)) > 0).any(axis=1)
    resp["n_failed"] = (fig.status.reshape(n, nc) != "ok").sum(axis=1).astype(np.int64)
    return details, resp
