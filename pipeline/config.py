"""The study's configuration: YAML, one section per stage, validated once here.

Everything downstream receives typed sections; nothing else reads YAML. A
bad value raises :class:`ConfigError` with one line naming the key, the value
and what is allowed; the CLI prints it and exits with code 2.

The stages' sections are here; the sections of the problem the config names
(top-level key ``problem``, :mod:`pipeline.problems`) are the problem's own
(the ISU's: :mod:`pipeline.problems.isu.config`), joined to these into one
validated :class:`Config` per problem.
"""
from __future__ import annotations

import copy
import difflib
import functools
import hashlib
import json
import math
from pathlib import Path
from typing import Literal, Optional

from pydantic import (BaseModel, ConfigDict, Field, PrivateAttr, ValidationError, create_model, field_validator,
                      model_validator)

from . import graph, yamlio
from .problems import DEFAULT_PROBLEM, PROBLEMS, problem_class
from .moo.selection import selection_names
from .surrogates import DEFAULT_CANDIDATES, METAMODELS, REFIT_MODES, REGIME_READINGS

#: The stages ``isu run`` / ``make all`` run, in order (the on-demand ``audit`` is not among them).
STAGES = graph.default_stages()

#: Config keys the outputs of each stage depend on (its lineage, from the graph): a stage refuses
#: inputs whose lineage differs from the current config's.
LINEAGE = {name: graph.lineage_params(name) for name in graph.stage_names()}


def code_digest(stage: str, problem: str = DEFAULT_PROBLEM) -> str:
    """Hash of the package sources the outputs of ``stage`` depend on (:func:`pipeline.graph.code_globs`;
    ``@code`` is the problem's own, its class's ``CODE``)."""
    root = Path(__file__).parent
    own = problem_class(problem).CODE
    globs = [g for pattern in graph.code_globs(stage) for g in (own if pattern == "@code" else (pattern,))]
    paths = {p for pattern in globs for p in root.glob(pattern) if p.is_file() and "__pycache__" not in p.parts}
    h = hashlib.sha256()
    for path in sorted(paths):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


class ConfigError(ValueError):
    """A configuration value that is not allowed (one line, names key, value and what is allowed)."""


class Section(BaseModel):
    """A config section: unknown keys are errors, values frozen once validated."""

    model_config = ConfigDict(extra="forbid", frozen=True)


_Section = Section


class RunSection(_Section):
    name: Optional[str] = None  # run folder under data_dir; default: the config file's stem
    data_dir: str = "data"
    jobs: int = Field(2, ge=1)  # stages `isu run` / `make all` runs side by side when their inputs are ready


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


class FitSection(_Section):
    """Metamodel candidates, validation and selection (:mod:`pipeline.stages.fit`)."""

    candidates: list[Literal[METAMODELS]] = Field(default_factory=lambda: list(DEFAULT_CANDIDATES), min_length=1)
    # responses a metamodel is fitted to (names of the problem's responses; default: every one)
    responses: Optional[list[str]] = Field(None, min_length=1)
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
    # knee | weighted | <objective>_bound (pipeline.moo.selection; checked against the problem's objectives)
    selection: str = "knee"
    # for "weighted": one weight per objective (the problem's order), on objectives normalised over the front;
    # default: equal weights
    weights: Optional[tuple[float, ...]] = None
    bound: Optional[float] = None  # for "<objective>_bound": minimise the other objectives under it
    polish: Literal["slsqp", "nelder-mead", "none"] = "slsqp"
    # the recommendation's decision set: verified-front designs within this share of the front's range of it
    decision_share: float = Field(0.02, ge=0, le=1)

    def objective_weights(self, n_objectives: int) -> tuple[float, ...]:
        """The weights, equal ones when none are given."""
        return self.weights if self.weights is not None else (1.0 / n_objectives,) * n_objectives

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
    reference_point: Optional[tuple[float, ...]] = None  # explicit, one value per objective, instead of the factor

    @field_validator("reference_point")
    @classmethod
    def _finite_positive(cls, v):
        if v is not None and not all(math.isfinite(x) and x > 0 for x in v):
            raise ValueError("need one value per objective, finite and > 0, or null for the reference_factor rule")
        return v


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
    """The stages' sections; :func:`config_model` adds those of the problem ``problem`` names."""

    problem: str = DEFAULT_PROBLEM  # the problem studied (pipeline.problems): isu-sine, the paper's study
    run: RunSection = RunSection()
    sample: SampleSection = SampleSection()
    simulate: SimulateSection = SimulateSection()
    fit: FitSection = FitSection()
    sensitivity: SensitivitySection = SensitivitySection()
    optimize: OptimizeSection = OptimizeSection()
    refine: RefineSection = RefineSection()
    verify: VerifySection = VerifySection()
    audit: AuditSection = AuditSection()
    report: ReportSection = ReportSection()
    replicates: ReplicatesSection = ReplicatesSection()
    _notes: tuple = PrivateAttr(default=())  # what parse_config changed, for the CLI to say (n_jobs capped)

    @property
    def notes(self) -> tuple[str, ...]:
        """One line per setting :func:`parse_config` changed (``n_jobs`` above the cores)."""
        return self._notes

    def lineage_hash(self, stage: str) -> str:
        """Hash of the config keys and the code the outputs of ``stage`` depend on (:data:`LINEAGE`)."""
        full = self.model_dump(mode="json")
        own = problem_class(self.problem).LINEAGE
        keys = [k for key in LINEAGE[stage] for k in (own.get(key, ()) if key.startswith("@") else (key,))]
        picked = {}
        for key in ("problem", *keys):
            node = full
            for part in key.split("."):
                node = node.get(part) if isinstance(node, dict) else None
            if node is not None or key in full:  # a key of another problem's sections is not this one's lineage
                picked[key] = node
        picked["code"] = code_digest(stage, self.problem)
        return hashlib.sha256(json.dumps(picked, sort_keys=True).encode()).hexdigest()[:16]

    def digest(self) -> str:
        # Optional sections left out and the default problem keep the digest a config had before they existed.
        dump = self.model_dump(mode="json")
        for key in [k for k, v in dump.items() if v is None]:
            dump.pop(key)
        if dump.get("problem") == DEFAULT_PROBLEM:
            dump.pop("problem")
        return hashlib.sha256(json.dumps(dump, sort_keys=True).encode()).hexdigest()[:16]


@functools.lru_cache(maxsize=None)
def config_model(problem: str = DEFAULT_PROBLEM) -> type:
    """The :class:`Config` of ``problem``: the stages' sections and the problem's (``SECTIONS`` of its class)."""
    cls = problem_class(problem)
    fields = {name: (typ, default) for name, (typ, default) in cls.SECTIONS.items()}
    name = f"Config_{problem.replace('-', '_')}"
    model = create_model(name, __base__=Config, __module__=__name__, **fields)
    globals()[name] = model  # so that a config pickles (workers receive it)
    return model


def __getattr__(name):
    """``Config_<problem>`` on first use (an unpickling worker looks it up here)."""
    for problem in PROBLEMS:
        if name == f"Config_{problem.replace('-', '_')}":
            return config_model(problem)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _check_against_problem(cfg) -> None:
    """The stage settings that name responses or objectives, against the problem's (ValueError, one line)."""
    cls = problem_class(cfg.problem)
    responses, objectives = tuple(cls.RESPONSE_NAMES), tuple(cls.OBJECTIVE_NAMES)
    for name in cfg.fit.responses or ():
        if name not in responses:
            raise ConfigError(f"config error: fit.responses: {name!r} is not a response of problem {cfg.problem!r}; "
                              f"allowed: {', '.join(responses)}")
    if cfg.fit.responses is not None and len(set(cfg.fit.responses)) != len(cfg.fit.responses):
        raise ConfigError(f"config error: fit.responses={cfg.fit.responses!r}: each response once")
    rules = selection_names(objectives)
    if cfg.optimize.selection not in rules:
        raise ConfigError(f"config error: optimize.selection={cfg.optimize.selection!r}: allowed {', '.join(rules)}")
    w = cfg.optimize.weights
    if w is not None and (len(w) != len(objectives) or any(not x >= 0 for x in w)):
        raise ConfigError(f"config error: optimize.weights={list(w)!r}: need {len(objectives)} weights >= 0, one per "
                          f"objective ({', '.join(objectives)})")
    ref = cfg.audit.reference_point
    if ref is not None and len(ref) != len(objectives):
        raise ConfigError(f"config error: audit.reference_point={list(ref)!r}: need one value per objective "
                          f"({', '.join(objectives)})")
    for name in objectives:
        if not hasattr(cfg.refine, f"tol_{name}"):
            raise ConfigError(f"config error: refine has no tolerance tol_{name} for objective {name!r} of problem "
                              f"{cfg.problem!r}")


def _format_error(err: ValidationError, raw: dict, model=None) -> str:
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
        section_fields = _fields_at(e["loc"][:-1], model)
        close = difflib.get_close_matches(str(e["loc"][-1]), section_fields, n=3)
        hint = f"did you mean {', '.join(close)}?" if close else f"allowed keys: {', '.join(section_fields)}"
        return f"config error: unknown key {loc!r}; {hint}"
    if isinstance(value, dict):  # a check across keys: the message names them
        return f"config error: {loc}: {msg}"
    return f"config error: {loc}={value!r}: {msg}"


def _fields_at(loc, model=None):
    model = model or config_model(DEFAULT_PROBLEM)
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
    problem = raw.get("problem", DEFAULT_PROBLEM)
    if problem not in PROBLEMS:
        raise ConfigError(f"config error: problem={problem!r}: allowed {', '.join(PROBLEMS)}")
    model = config_model(problem)
    try:
        cfg = model.model_validate(raw)
    except ValidationError as err:
        raise ConfigError(_format_error(err, raw, model)) from None
    _check_against_problem(cfg)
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
