"""The paper's study as a problem: the ISU under sinusoidal road input (Sun, Chang, Kim, Appl. Sci. 2025).

Design variables L1, L3, Dz, Dd [m] and n (the integer number of orifices);
nine conditions (temperature x frequency at one amplitude); objectives f1
(mean + lambda sigma of the RMS body acceleration over the conditions) and f2
(the peak side force); constraints max_rms <= the RMS limit (a response) and
L2_min <= L2 <= L2_max (L2 the crank length, exact: a closed form of L1).
Both readings of MODEL.md section 7 (the worst steady state, the start from
rest) are this one problem, chosen by ``study.orbit``.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ...model.parameters import BASELINE_DESIGN, PAPER_OPTIMUM_DESIGN
from ...model.study import CONSTRAINT_RESPONSE, OBJECTIVES, RESPONSES, crank_length_of, evaluate_designs
from ...problem import Composition, DesignSpace, Evaluation, Limit, Response, Variable
from .config import DesignSpaceSection, ModelSection, StudySection, TerrainSection, TrajectoriesSection
from .features import orifice_features
from .frames import READING_COLUMNS, study_frames, verify_frames

#: Variable -> (unit, display label, factor to the label's unit).
_DISPLAY = {"L1": ("m", "L1 [m]", 1.0), "L3": ("m", "L3 [m]", 1.0), "Dz": ("m", "Dz [mm]", 1e3),
            "Dd": ("m", "Dd [mm]", 1e3), "n": ("-", "n [-]", 1.0)}


@dataclass(frozen=True)
class StudyFormula:
    """A response of per-condition values by the study's formula (picklable, for stored metamodels)."""

    response: str
    quantity: str  # "rms" or "side"
    settings: object  # StudySettings: lambda and the deviation of f1

    def __call__(self, values):
        compute = {r.name: r.compute for r in RESPONSES}[self.response]
        rms, side = (values, None) if self.quantity == "rms" else (None, values)
        return np.asarray(compute(rms, side, self.settings), dtype=float)


def _response(o) -> Response:
    return Response(o.name, o.unit, o.label, o.tex, o.description)


class IsuSine:
    """The ISU study of paper Section 4 (:class:`pipeline.problem.Problem`).

    Attributes beyond the protocol, for the ISU's own code (the CLI, the
    trajectories stage, the report's model figures): ``config``, ``params``
    (:class:`~pipeline.model.parameters.ISUParameters`), ``eos``, ``ride``
    (:class:`~pipeline.model.ride.RideSettings`), ``study``
    (:class:`~pipeline.model.study.StudySettings`), ``lower`` / ``upper``.
    """

    name = "isu-sine"
    #: Config sections of this problem: name -> (type, default).
    SECTIONS = {"model": (ModelSection, ModelSection()), "study": (StudySection, StudySection()),
                "design_space": (DesignSpaceSection, DesignSpaceSection()),
                "trajectories": (TrajectoriesSection, TrajectoriesSection()),
                "terrain": (TerrainSection | None, None)}
    #: The config keys behind the graph's placeholders (:mod:`pipeline.graph`): the design space and L2, the
    #: full model, the trajectories stage's figures.
    LINEAGE = {"@space": ("design_space", "model.parameters"), "@model": ("model", "study"),
               "@figures": ("trajectories", "terrain", "run.companion")}  # terrain: the companion table's
    #: The problem's own sources (relative to ``pipeline/``), in every simulating stage's code digest.
    CODE = ("model/**/*.py", "problems/isu/*.py")
    #: Its report's sources (the report stage's code digest: ``@report`` in the graph).
    REPORT_CODE = ("problems/isu/report/*.py",)
    RESPONSE_NAMES = tuple(r.name for r in RESPONSES)
    OBJECTIVE_NAMES = tuple(o.name for o in OBJECTIVES)
    #: The regime labels of the responses table: per condition (``stop_<label>``) and per design.
    regime_prefix = "stop_"
    regime_column = "stop_contact"
    regime_word = "stop"
    #: The verify stage's columns beyond the responses: both readings' objectives (MODEL.md 7).
    verify_columns = (*READING_COLUMNS, "worst_differs")

    def __init__(self, cfg):
        self.config = cfg
        self.params = cfg.model.isu_parameters()
        self.eos = cfg.model.eos
        self.ride = cfg.model.ride.settings()
        self.study = cfg.study.settings()
        ds = cfg.design_space
        self.space = DesignSpace([Variable(k, *getattr(ds, k), unit=u, integer=(k == "n"), label=lab, scale=f)
                                  for k, (u, lab, f) in _DISPLAY.items()])
        self.lower, self.upper = self.space.lower, self.space.upper
        self.features = orifice_features(self.space)
        self.objectives = tuple(_response(o) for o in OBJECTIVES)
        self.responses = tuple(_response(r) for r in RESPONSES)
        s = self.study
        self.limits = (Limit(CONSTRAINT_RESPONSE.name, upper=s.rms_limit, unit="m/s^2", key="rms",
                             description="every condition's RMS body acceleration"),
                       Limit("L2", s.L2_min, s.L2_max, unit="m", exact=True, method="crank_length_of",
                             description="the crank length (installation), a closed form of L1"))
        self.derived_names = ("L2",)
        self.references = {"baseline": dict(BASELINE_DESIGN), "paper_optimum": dict(PAPER_OPTIMUM_DESIGN)}
        self.reference_labels = {"baseline": "the baseline", "paper_optimum": "the paper's optimum"}

    def derived(self, X):
        return {"L2": crank_length_of(np.atleast_2d(np.asarray(X, dtype=float)), self.params)}

    def condition_labels(self):
        """Column names of the per-condition RMS values, e.g. ``rms_T20_f1``."""
        return [f"rms_T{c.temperature_C:g}_f{c.frequency_Hz:g}" for c in self.study.conditions]

    def condition_suffixes(self):
        """The conditions' labels without the quantity prefix (``T20_f1``)."""
        return [label.removeprefix("rms_") for label in self.condition_labels()]

    def composition(self, response):
        """f1 and max_rms of the per-condition RMS, f2 of the per-condition peak side force (MODEL.md 7)."""
        quantity = {"f1": "rms", "max_rms": "rms", "f2": "side"}.get(response)
        if quantity is None:
            return None
        return Composition(response, quantity + "_", StudyFormula(response, quantity, self.study))

    def build_report(self, inputs, manifest, figure_dpi):
        """The paper's report of a run (:func:`pipeline.problems.isu.report.build_report`)."""
        from .report import build_report

        return build_report(inputs, manifest, self, figure_dpi)

    def figure_runs(self, inputs, section):
        """The trajectories stage's runs (:func:`pipeline.problems.isu.trajectories.figure_runs`) and both
        studies' table (:func:`pipeline.problems.isu.companion.both_studies`)."""
        from .companion import both_studies
        from .trajectories import figure_runs

        return {**figure_runs(inputs, section, self),
                "companion.csv": both_studies(self, inputs["optimum.json"], inputs.get("companion:optimum.json"))}

    def evaluate(self, X, sample_ids, verify=False):
        """The full model: the study's reading, or (``verify``) every steady state with both readings' columns."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if not verify:
            result = evaluate_designs(X, self.study, self.params, eos=self.eos, ride_settings=self.ride)
            sims, resp = study_frames(result, self, sample_ids)
            return Evaluation(resp, sims)
        # Every steady state, so that both readings come from one simulation (the start from rest is one start).
        result = evaluate_designs(X, replace(self.study, orbit="worst"), self.params, eos=self.eos,
                                  ride_settings=self.ride)
        sims, resp = verify_frames(result, self, sample_ids)
        return Evaluation(resp, sims)
