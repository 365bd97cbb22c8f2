"""The study's configuration: YAML, one section per stage, validated once here.

Everything downstream receives typed sections; nothing else reads YAML. A
bad value raises :class:`ConfigError` with one line naming the key, the value
and what is allowed; the CLI prints it and exits with code 2.

(Over 400 lines on purpose: the schema is one concept, and a reader of
``configs/paper.yaml`` finds every section's keys, defaults and checks here,
in the order of the file.)
"""
from __future__ import annotations

import copy
import difflib
import hashlib
import json
import math
from pathlib import Path
from typing import Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, ValidationError, field_validator, model_validator

from . import graph, yamlio
from .model.parameters import (CHARGE_CHOICES, CHECK_VALVE_CHOICES, DESIGN_VARIABLES, EOS_CHOICES,
                               ISUParameters, temperature_problem)
from .model.ride import RideSettings
from .model.study import OBJECTIVES, ORBIT_CHOICES, RESPONSES, StudySettings
from .moo.selection import selection_names
from .surrogates import DEFAULT_CANDIDATES, METAMODELS, REFIT_MODES, REGIME_READINGS

#: The stages ``isu run`` / ``make all`` run, in order (the on-demand ``audit`` is not among them).
STAGES = graph.default_stages()

#: Config keys the outputs of each stage depend on (its lineage, from the graph): a stage refuses
#: inputs whose lineage differs from the current config's.
LINEAGE = {name: graph.lineage_params(name) for name in graph.stage_names()}


def code_digest(stage: str) -> str:
    """Hash of the package sources the outputs of ``stage`` depend on (:func:`pipeline.graph.code_globs`)."""
    root = Path(__file__).parent
    paths = {p for pattern in graph.code_globs(stage) for p in root.glob(pattern)
             if p.is_file() and "__pycache__" not in p.parts}
    h = hashlib.sha256()
    for path in sorted(paths):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


class ConfigError(ValueError):
    """A configuration value that is not allowed (one line, names key, value and what is allowed)."""


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _in_model_range(temperatures_C):
    for T in temperatures_C:
        why = temperature_problem(T)
        if why:
            raise ValueError(f"temperature {T}: {why}")
    return temperatures_C


class RunSection(_Section):
    name: Optional[str] = None  # run folder under data_dir; default: the config file's stem
    data_dir: str = "data"
    jobs: int = Field(2, ge=1)  # stages `isu run` / `make all` runs side by side when their inputs are ready


#: RideSection key -> RideSettings field (the config names carry the unit); the defaults are RideSettings'.
_RIDE_FIELDS = {"max_step_s": "max_step", "min_steps_per_period": "min_steps_per_period", "max_time_s": "max_time",
                "max_orbit": "max_orbit", "window_orbits": "window_orbits", "rms_rtol": "rms_rtol",
                "state_tol": "state_tol", "shooting": "shooting", "start_travel": "start_travel",
                "start_velocity": "start_velocity", "start_max_time_s": "start_max_time",
                "law_table": "law_table"}
_RIDE = RideSettings()
_STUDY = StudySettings(conditions=())


class RideSection(_Section):
    """Numerical settings of the ride simulation (:class:`RideSettings`, whose defaults these are)."""

    max_step_s: float = Field(_RIDE.max_step, gt=0)
    min_steps_per_period: int = Field(_RIDE.min_steps_per_period, ge=8)
    max_time_s: float = Field(_RIDE.max_time, gt=0)
    max_orbit: int = Field(_RIDE.max_orbit, ge=1, le=32)
    window_orbits: int = Field(_RIDE.window_orbits, ge=1)
    rms_rtol: float = Field(_RIDE.rms_rtol, gt=0, lt=1)
    state_tol: float = Field(_RIDE.state_tol, gt=0, lt=1)
    shooting: bool = _RIDE.shooting
    # The grid of starts of each condition (MODEL.md section 6.1; the worst reading runs them all):
    start_travel: tuple[float, ...] = _RIDE.start_travel  # fractions of the travel to the stop on that side
    start_velocity: tuple[float, ...] = _RIDE.start_velocity  # body velocity x_s'(0) [m/s]
    start_max_time_s: float = Field(_RIDE.start_max_time, gt=0)  # cap of every start but rest [s]
    law_table: bool = _RIDE.law_table  # the linkage's part of the law from per-design splines (exact to 1e-9)

    @field_validator("start_travel", "start_velocity")
    @classmethod
    def _grid_of_starts(cls, v, info):
        travel = info.field_name == "start_travel"
        bad = [x for x in v if not math.isfinite(x) or (travel and not -1.0 <= x <= 1.0)]
        if bad:
            raise ValueError(f"{bad[0]!r} is not allowed: need " + ("fractions of the travel to the stop on that "
                             "side, in [-1, 1]" if travel else "finite body velocities [m/s]"))
        if 0.0 not in v or len(set(v)) != len(v):
            raise ValueError("need distinct values, 0 among them (the start from rest)")
        return v

    def settings(self) -> RideSettings:
        return RideSettings(**{field: getattr(self, key) for key, field in _RIDE_FIELDS.items()})


class ModelSection(_Section):
    eos: Literal[EOS_CHOICES] = "bb"
    charge: Literal[CHARGE_CHOICES] = "recharged"
    check_valve: Literal[CHECK_VALVE_CHOICES] = "compression"
    parameters: dict[str, float] = Field(default_factory=dict)  # overrides of Table A1 (ISUParameters fields)
    ride: RideSection = RideSection()

    @field_validator("parameters")
    @classmethod
    def _known_parameters(cls, v):
        names = [n for n in ISUParameters.field_names() if n not in ("charge", "check_valve")]
        for key in v:
            if key not in names:
                close = difflib.get_close_matches(key, names, n=3)
                hint = f"; did you mean {', '.join(close)}?" if close else f"; allowed: {', '.join(names)}"
                raise ValueError(f"unknown parameter {key!r}{hint}")
        try:
            ISUParameters(**v)
        except ValueError as e:
            raise ValueError(str(e)) from None
        return v

    def isu_parameters(self) -> ISUParameters:
        return ISUParameters(charge=self.charge, check_valve=self.check_valve, **self.parameters)


class StudySection(_Section):
    """The study's conditions, objectives and constraints (:class:`StudySettings`, whose defaults these are)."""

    temperatures_C: list[float] = Field(default_factory=lambda: [20.0, 70.0, 120.0], min_length=1)
    frequencies_Hz: list[float] = Field(default_factory=lambda: [1.0, 2.0, 3.0], min_length=1)
    amplitude_m: float = Field(0.05, gt=0)
    robustness_weight: float = Field(_STUDY.robustness_weight, ge=0)  # lambda in f1 = mu + lambda sigma
    deviation: Literal["population", "sample"] = _STUDY.deviation
    rms_limit_m_s2: float = Field(_STUDY.rms_limit, gt=0)
    L2_min_m: float = Field(_STUDY.L2_min, gt=0)
    L2_max_m: float = Field(_STUDY.L2_max, gt=0)
    orbit: Literal[ORBIT_CHOICES] = _STUDY.orbit  # worst: every steady state (MODEL.md 7) | from_rest: the paper's

    @field_validator("frequencies_Hz")
    @classmethod
    def _positive_f(cls, v):
        for f in v:
            if not f > 0:
                raise ValueError(f"frequency {f}: must be > 0 Hz")
        return v

    @field_validator("temperatures_C")
    @classmethod
    def _model_temperatures(cls, v):
        return _in_model_range(v)

    @model_validator(mode="after")
    def _l2_order(self):
        if not self.L2_min_m < self.L2_max_m:
            raise ValueError(f"L2_min_m={self.L2_min_m} must be below L2_max_m={self.L2_max_m}")
        return self

    def settings(self, temperatures_C=None, frequencies_Hz=None, amplitude_m=None, orbit=None) -> StudySettings:
        """The study settings, over the full grid of temperatures x frequencies.

        Parameters
        ----------
        temperatures_C, frequencies_Hz : list of float, optional
            Conditions instead of the section's (the CLI's ``--temperature``,
            ``--frequency``) [degC], [Hz].
        amplitude_m : float, optional
            Road amplitude instead of the section's [m].
        orbit : {"worst", "from_rest"}, optional
            The reading instead of the section's (the CLI's ``--orbit``).
        """
        pick = lambda given, own: own if given is None else given
        return StudySettings.grid(pick(temperatures_C, self.temperatures_C), pick(frequencies_Hz, self.frequencies_Hz),
                                  pick(amplitude_m, self.amplitude_m), robustness_weight=self.robustness_weight,
                                  deviation=self.deviation, rms_limit=self.rms_limit_m_s2, L2_min=self.L2_min_m,
                                  L2_max=self.L2_max_m, orbit=pick(orbit, self.orbit))


class DesignSpaceSection(_Section):
    """Bounds of the design variables: L1, L3, Dz, Dd in m, n an integer count."""

    L1: tuple[float, float] = (0.35, 0.60)
    L3: tuple[float, float] = (0.20, 0.36)
    Dz: tuple[float, float] = (0.002, 0.006)
    Dd: tuple[float, float] = (0.004, 0.012)
    n: tuple[int, int] = (2, 5)

    @model_validator(mode="after")
    def _ordered(self):
        for name in DESIGN_VARIABLES:
            lo, hi = getattr(self, name)
            if not lo < hi:
                raise ValueError(f"{name}: lower bound {lo} must be below upper bound {hi}")
            if not lo > 0:
                raise ValueError(f"{name}: lower bound {lo} must be > 0")
        return self

    def bounds(self):
        """(lower, upper) arrays in DESIGN_VARIABLES order."""
        import numpy as np

        lo = np.array([getattr(self, k)[0] for k in DESIGN_VARIABLES], dtype=float)
        hi = np.array([getattr(self, k)[1] for k in DESIGN_VARIABLES], dtype=float)
        return lo, hi


class SampleSection(_Section):
    n_samples: int = Field(380, gt=0)
    method: Literal["scipy-lhs", "smt-ese", "smt-maximin"] = "scipy-lhs"
    seed: int = 2025


class SimulateSection(_Section):
    n_jobs: int = Field(2, ge=1)
    batch_size: int = Field(10, ge=1)  # designs per worker call
    backend: Literal["loky", "dask"] = "loky"
    scheduler_address: Optional[str] = None  # dask.distributed scheduler, e.g. tcp://10.0.0.5:8786
    max_failed_share: float = Field(0.5, ge=0, le=1)
    progress: bool = True

    @model_validator(mode="after")
    def _dask_address(self):
        if self.backend == "dask" and not self.scheduler_address:
            raise ValueError("backend 'dask' needs scheduler_address (e.g. tcp://host:8786)")
        return self


#: Responses a metamodel can be fitted to: the study's objectives and its constraint response.
RESPONSE_NAMES = tuple(r.name for r in RESPONSES)
#: How optimize picks a point of the front: the knee, a weighted sum, or one objective under a bound.
SELECTIONS = selection_names(o.name for o in OBJECTIVES)  # the rules of pipeline.moo.selection


class FitSection(_Section):
    """Metamodel candidates, validation and selection (:mod:`pipeline.stages.fit`)."""

    candidates: list[Literal[METAMODELS]] = Field(default_factory=lambda: list(DEFAULT_CANDIDATES), min_length=1)
    responses: list[Literal[RESPONSE_NAMES]] = Field(default_factory=lambda: list(RESPONSE_NAMES), min_length=1)
    test_fraction: float = Field(0.2, gt=0, lt=1)
    cv_folds: int = Field(5, ge=2)
    criterion: Literal["r2", "rmse"] = "r2"
    select_by: Literal["cv", "test"] = "cv"  # the split whose score selects: CV of the training split, or test
    # the CV folds' refits from the training-split fit: keep its hyperparameters, re-optimise from them, or not
    cv_hyperparameters: Literal[REFIT_MODES] = "fixed"
    final_hyperparameters: Literal[REFIT_MODES] = "fixed"  # the selected model's refit on all designs
    log_responses: bool = False  # fit log(y) (positive responses spanning decades)
    # how gp_regimes / gp_composed read their regimes: the likelier one's value, or the probability-weighted mean
    regime_reading: Literal[REGIME_READINGS] = "likeliest"
    n_jobs: int = Field(2, ge=1)  # processes for the response groups (same results for any value)
    seed: int = 2025

    @field_validator("candidates")
    @classmethod
    def _distinct(cls, v):
        if len(set(v)) != len(v):
            raise ValueError(f"candidates {v}: each name at most once")
        return v


class SensitivitySection(_Section):
    n_base: int = Field(4096, gt=0)  # scipy's n: a power of two
    n_resamples: int = Field(200, ge=10)  # bootstrap resamples for the confidence intervals
    confidence: float = Field(0.95, gt=0, lt=1)
    seed: int = 2025

    @field_validator("n_base")
    @classmethod
    def _power_of_two(cls, v):
        if v & (v - 1):
            raise ValueError(f"n_base={v}: must be a power of two (scipy.stats.sobol_indices)")
        return v


class OptimizeSection(_Section):
    pop_size: int = Field(100, ge=4)
    n_gen: int = Field(200, ge=1)
    seed: int = 2025
    selection: Literal[SELECTIONS] = "knee"
    # for "weighted": one weight per objective (OBJECTIVES order), on objectives normalised over the front
    weights: tuple[float, ...] = (1.0 / len(OBJECTIVES),) * len(OBJECTIVES)
    bound: Optional[float] = None  # for "<objective>_bound": minimise the other objectives under it
    polish: Literal["slsqp", "nelder-mead", "none"] = "slsqp"
    # the recommendation's decision set: verified-front designs within this share of the front's range of it
    decision_share: float = Field(0.02, ge=0, le=1)

    @field_validator("weights")
    @classmethod
    def _one_weight_per_objective(cls, v):
        names = ", ".join(o.name for o in OBJECTIVES)
        if len(v) != len(OBJECTIVES) or any(not w >= 0 for w in v):
            raise ValueError(f"weights {list(v)}: need {len(OBJECTIVES)} weights >= 0, one per objective ({names})")
        return v

    @model_validator(mode="after")
    def _bound_given(self):
        if self.selection.endswith("_bound") and self.bound is None:
            raise ValueError(f"selection {self.selection!r} needs 'bound'")
        return self


class RefineSection(_Section):
    """Adaptive infill between optimize and verify (:mod:`pipeline.stages.refine`)."""

    max_rounds: int = Field(6, ge=0)  # 0: refine off (the final front and optimum are the initial ones)
    batch_size: int = Field(10, ge=1)  # designs simulated per round (front points, the chosen one included)
    boundary_designs: int = Field(2, ge=0)  # of batch_size: near the predicted regime boundary (with a classifier)
    max_designs: int = Field(80, ge=1)  # budget of infill designs over all rounds
    tol_f1: float = Field(0.01, gt=0)  # relative error at the chosen point, prediction made before it was simulated
    tol_f2: float = Field(0.01, gt=0)
    hv_share: float = Field(0.005, gt=0)  # the verified front's hypervolume changed by less than this in a round
    uncertain_band: tuple[float, float] = (0.2, 0.8)  # predicted stop-regime probability counted as uncertain
    # each round's reoptimisation: NSGA-II from the last front (padded with random designs), this many generations
    n_gen: int = Field(50, ge=1)
    hyperparameters: Literal[REFIT_MODES] = "fixed"  # each round's refit: keep the fit's hyperparameters, or not
    hyperparameters_after_miss: Literal[REFIT_MODES] = "warm"  # the refit after a refuted proposal
    n_jobs: int = Field(2, ge=1)  # parallel simulations (not in the lineage: same results)
    seed: int = 2025  # the perturbations that look for boundary and miss designs
    miss_designs: int = Field(2, ge=0)  # designs around a refuted proposal in the next round (of batch_size)
    final_designs: int = Field(30, ge=0)  # after the rounds, within max_designs: by hypervolume gain, then the boundary
    # last, within max_designs (kept from final_designs): a compass search on the full model from the verified
    # front's extremes and its knee, each step kept when it adds hypervolume (pipeline.moo.walk); 0: off
    anchor_designs: int = Field(40, ge=0)
    # the rounds' proposals keep a predicted stop probability <= this (a margin from the regime boundary); null: none
    proposal_stop_probability: Optional[float] = Field(0.2, ge=0, le=1)
    optimism: float = Field(1.0, ge=0)  # front designs by the hypervolume gain of prediction - optimism x std
    refuted_radius: float = Field(0.08, gt=0, le=1)  # zone around a refuted proposal the optimizer avoids [unit cube]

    @field_validator("uncertain_band")
    @classmethod
    def _band(cls, v):
        if not 0.0 <= v[0] < v[1] <= 1.0:
            raise ValueError("need [low, high] with 0 <= low < high <= 1 (probabilities of the stop regime)")
        return v

    @model_validator(mode="after")
    def _room_for_the_front(self):
        if self.boundary_designs >= self.batch_size:
            raise ValueError(f"boundary_designs={self.boundary_designs} must be below batch_size={self.batch_size} "
                             "(each round simulates the chosen point)")
        return self


class VerifySection(_Section):
    verify_front: bool = True  # also run the full model at Pareto points
    front_points: int | Literal["all"] = 20  # how many, spread along the front; "all" or 0: every point

    @field_validator("front_points", mode="before")
    @classmethod
    def _count_or_all(cls, v):
        if v == "all" or (isinstance(v, int) and not isinstance(v, bool) and v >= 0):
            return v
        raise ValueError("must be an integer >= 0 or 'all' (0 or 'all': every Pareto point)")


class TrajectoriesSection(_Section):
    """The baseline runs the report's figures draw (Figs. 7-12)."""

    amplitude_m: float = Field(0.2, gt=0)  # Figs. 10-11 of the paper use 0.2 m
    frequency_Hz: float = Field(3.0, gt=0)
    temperatures_C: list[float] = Field(default_factory=lambda: [20.0, 120.0], min_length=1)

    @field_validator("temperatures_C")
    @classmethod
    def _model_temperatures(cls, v):
        return _in_model_range(v)


class AuditSection(_Section):
    """NSGA-II on the full model, run on demand (``make audit``; :mod:`pipeline.stages.audit`).

    The hypervolumes of the audit's front and of the surrogate pipeline's
    verified front share one reference point: ``reference_point`` when given,
    else ``reference_factor`` x the baseline design's full-model (f1, f2).
    """

    pop_size: int = Field(40, ge=4)
    n_gen: int = Field(25, ge=1)  # pop_size x n_gen designs (the initial population counts as generation 1)
    seed: int = 2025
    n_jobs: int = Field(2, ge=1)  # parallel simulations (not in the lineage: same results)
    batch_size: int = Field(10, ge=1)  # designs per worker call and per checkpoint (not in the lineage)
    reference_factor: float = Field(1.1, gt=0)  # reference point = this x the baseline's full-model (f1, f2)
    reference_point: Optional[tuple[float, float]] = None  # explicit (f1 [m/s^2], f2 [N]) instead of the factor

    @field_validator("reference_point")
    @classmethod
    def _finite_positive(cls, v):
        if v is not None and not all(math.isfinite(x) and x > 0 for x in v):
            raise ValueError("need [f1, f2], finite and > 0 (m/s^2, N), or null for the reference_factor rule")
        return v


class TerrainSection(_Section):
    """The terrain study (MODEL.md section 9; optional: :class:`~.model.terrain.TerrainStudySettings` and
    :class:`~.model.terrain.TerrainSettings`, whose defaults these are). No stage reads it yet;
    ``isu evaluate --config`` and ``isu ride-limit --config`` do."""

    road_class: str = "D"
    speeds_m_s: list[float] = Field(default_factory=lambda: [5.0, 10.0, 15.0], min_length=1)
    temperatures_C: list[float] = Field(default_factory=lambda: [20.0, 70.0, 120.0], min_length=1)
    seeds: list[int] = Field(default_factory=lambda: [1, 2, 3], min_length=1)
    robustness_weight: float = Field(3.0, ge=0)  # lambda in f1 = mu + lambda sigma of a_w
    deviation: Literal["population", "sample"] = "population"
    L2_min_m: float = Field(0.13, gt=0)
    L2_max_m: float = Field(0.19, gt=0)
    limit_class: str = "E"  # the ride-limiting speed: ISO 8608 class, a_w limit, grid of speeds, temperature
    limit_m_s2: float = Field(1.0, gt=0)
    limit_speeds_m_s: list[float] = Field(default_factory=lambda: [float(v) for v in range(2, 21, 2)], min_length=1)
    limit_temperature_C: float = 20.0
    sample_rate_Hz: float = Field(2000.0, ge=2000.0)  # of x_s'' for the Wk filter (MODEL.md 9: at least 2 kHz)
    samples_per_step: int = Field(4, ge=1)  # the RK4 step: samples_per_step / sample_rate_Hz, at most 2.5 ms
    t_settle_s: float = Field(10.0, ge=0)
    t_window_s: float = Field(60.0, gt=0)
    start: Literal["static", "level"] = "static"  # at rest on the road (MODEL.md 9) or at x_s(0) = 0

    @field_validator("seeds")
    @classmethod
    def _seeds(cls, v):
        if any(s < 0 for s in v):
            raise ValueError(f"seed {min(v)}: road seeds must be >= 0")
        return v

    @model_validator(mode="after")
    def _settings_hold(self):
        self.settings()
        self.numerics()
        return self

    def settings(self, **changes):
        """The terrain study's settings (``changes``: TerrainStudySettings fields instead of the section's)."""
        from .model.terrain import TerrainStudySettings

        own = dict(road_class=self.road_class, speeds=self.speeds_m_s, temperatures_C=self.temperatures_C,
                   seeds=self.seeds, robustness_weight=self.robustness_weight, deviation=self.deviation,
                   L2_min=self.L2_min_m, L2_max=self.L2_max_m, limit_class=self.limit_class, limit=self.limit_m_s2,
                   limit_speeds=self.limit_speeds_m_s, limit_temperature_C=self.limit_temperature_C)
        own.update({k: v for k, v in changes.items() if v is not None})
        return TerrainStudySettings(**own)

    def numerics(self):
        """The runs' numerical settings (:class:`~.model.terrain.TerrainSettings`)."""
        from .model.terrain import TerrainSettings

        return TerrainSettings(sample_rate=self.sample_rate_Hz, samples_per_step=self.samples_per_step,
                               t_settle=self.t_settle_s, t_window=self.t_window_s, start=self.start)


class ReportSection(_Section):
    figure_dpi: int = Field(110, ge=50, le=600)


class ReplicatesSection(_Section):
    """The study over several sample seeds (``isu replicates``, :mod:`pipeline.replicates`; not in ``make all``)."""

    seeds: list[int] = Field(default_factory=lambda: [1, 2, 3, 4, 5], min_length=1)  # sample.seed of each run
    # the best hypervolume known for this study (same reference rule), to rate each seed's verified front by
    reference_hypervolume: Optional[float] = Field(None, gt=0)

    @field_validator("seeds")
    @classmethod
    def _distinct(cls, v):
        if len(set(v)) != len(v):
            raise ValueError(f"seeds {v}: each seed once")
        return v


class Config(_Section):
    run: RunSection = RunSection()
    model: ModelSection = ModelSection()
    study: StudySection = StudySection()
    design_space: DesignSpaceSection = DesignSpaceSection()
    sample: SampleSection = SampleSection()
    simulate: SimulateSection = SimulateSection()
    fit: FitSection = FitSection()
    sensitivity: SensitivitySection = SensitivitySection()
    optimize: OptimizeSection = OptimizeSection()
    refine: RefineSection = RefineSection()
    verify: VerifySection = VerifySection()
    trajectories: TrajectoriesSection = TrajectoriesSection()
    audit: AuditSection = AuditSection()
    report: ReportSection = ReportSection()
    replicates: ReplicatesSection = ReplicatesSection()
    terrain: Optional[TerrainSection] = None  # the terrain study (MODEL.md 9), only where a config asks for it
    _notes: tuple = PrivateAttr(default=())  # what parse_config changed, for the CLI to say (n_jobs capped)

    @property
    def notes(self) -> tuple[str, ...]:
        """One line per setting :func:`parse_config` changed (``n_jobs`` above the cores)."""
        return self._notes

    def lineage_hash(self, stage: str) -> str:
        """Hash of the config keys and the code the outputs of ``stage`` depend on (:data:`LINEAGE`)."""
        full = self.model_dump(mode="json")
        picked = {}
        for key in LINEAGE[stage]:
            node = full
            for part in key.split("."):
                node = node[part]
            picked[key] = node
        picked["code"] = code_digest(stage)
        return hashlib.sha256(json.dumps(picked, sort_keys=True).encode()).hexdigest()[:16]

    def digest(self) -> str:
        # A config without the optional terrain section keeps the digest it had before the section existed.
        dump = self.model_dump(mode="json", exclude={"terrain"} if self.terrain is None else None)
        return hashlib.sha256(json.dumps(dump, sort_keys=True).encode()).hexdigest()[:16]


def _format_error(err: ValidationError, raw: dict) -> str:
    e = err.errors()[0]
    loc = ".".join(str(p) for p in e["loc"])
    node = raw
    value = "<missing>"
    try:
        for p in e["loc"]:
            node = node[p]
        value = node
    except (KeyError, IndexError, TypeError):
        pass
    msg = e["msg"].removeprefix("Value error, ")
    if e["type"] == "extra_forbidden":
        section_fields = _fields_at(e["loc"][:-1])
        close = difflib.get_close_matches(str(e["loc"][-1]), section_fields, n=3)
        hint = f"did you mean {', '.join(close)}?" if close else f"allowed keys: {', '.join(section_fields)}"
        return f"config error: unknown key {loc!r}; {hint}"
    if isinstance(value, dict):  # a check across keys: the message names them
        return f"config error: {loc}: {msg}"
    return f"config error: {loc}={value!r}: {msg}"


def _fields_at(loc):
    model = Config
    for part in loc:
        ann = model.model_fields.get(part)
        if ann is None or not isinstance(ann.annotation, type) or not issubclass(ann.annotation, BaseModel):
            return []
        model = ann.annotation
    return list(model.model_fields)


def apply_overrides(raw: dict, overrides) -> dict:
    """Apply ``section.key=value`` overrides (value parsed as YAML)."""
    raw = copy.deepcopy(raw)
    for item in overrides or ():
        if "=" not in item:
            raise ConfigError(f"--set {item!r}: expected section.key=value")
        key, value = item.split("=", 1)
        parts = key.strip().split(".")
        node = raw
        for p in parts[:-1]:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise ConfigError(f"--set {item!r}: {p!r} is not a section")
        try:
            node[parts[-1]] = yamlio.load(value)
        except yamlio.YAMLInputError as e:
            raise ConfigError(f"--set {item!r}: the value is not valid YAML ({e})") from None
    return raw


def parse_config(raw: dict, default_name: str = "run") -> Config:
    """Validate a config mapping; raises ConfigError with one line."""
    if not isinstance(raw, dict):
        raise ConfigError("config error: the file must hold a mapping of sections")
    try:
        cfg = Config.model_validate(raw)
    except ValidationError as err:
        raise ConfigError(_format_error(err, raw)) from None
    if cfg.run.name is None:
        cfg = cfg.model_copy(update={"run": cfg.run.model_copy(update={"name": default_name})})
    return _cap_jobs(cfg)


#: Sections whose ``n_jobs`` starts that many worker processes (each holds the model: about 135 MB).
JOB_SECTIONS = ("simulate", "fit", "refine", "audit")


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity where the OS has one)."""
    import os

    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def _cap_jobs(cfg: Config) -> Config:
    """``cfg`` with every ``n_jobs`` above :func:`available_cores` set to it, and a note of each in ``notes``."""
    cores, update, notes = available_cores(), {}, []
    for name in JOB_SECTIONS:
        section = getattr(cfg, name)
        if section.n_jobs > cores:
            update[name] = section.model_copy(update={"n_jobs": cores})
            notes.append(f"note: {name}.n_jobs={section.n_jobs} capped at the {cores} cores of this machine "
                         "(more workers than cores only add memory, about 135 MB each)")
    if update:
        cfg = cfg.model_copy(update=update)
        cfg._notes = tuple(notes)
    return cfg


def load_config(path, overrides=()) -> Config:
    """Read, override and validate a YAML config file."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config error: file {str(path)!r} not found")
    try:
        raw = yamlio.load(path.read_text())
    except yamlio.YAMLInputError as e:
        raise ConfigError(f"config error: {path} is not valid YAML: {e}") from None
    if raw is None or raw == {}:  # a truncated file must not run the paper study on the defaults
        raise ConfigError(f"config error: {path} is empty; a config that wants the built-in defaults says so "
                          "with at least `run: {name: ...}`")
    raw = apply_overrides(raw, overrides)
    return parse_config(raw, default_name=path.stem)


class ModelContext:
    """What the full model needs, built once from a validated config.

    Attributes
    ----------
    config : Config
        The whole validated config (for stages that need other sections).
    params : ISUParameters
    eos : str
    ride : RideSettings
    study : StudySettings
    lower, upper : ndarray, shape (5,)
        Design bounds in DESIGN_VARIABLES order.
    """

    def __init__(self, cfg: Config):
        self.config = cfg
        self.params = cfg.model.isu_parameters()
        self.eos = cfg.model.eos
        self.ride = cfg.model.ride.settings()
        self.study = cfg.study.settings()
        self.lower, self.upper = cfg.design_space.bounds()

    def condition_labels(self):
        """Column names of the per-condition RMS values, e.g. ``rms_T20_f1``."""
        return [f"rms_T{c.temperature_C:g}_f{c.frequency_Hz:g}" for c in self.study.conditions]
