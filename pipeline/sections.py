"""The stages' config sections (one per stage, keys, defaults and checks in the order of
``configs/paper.yaml``); :mod:`pipeline.config` joins them with the problem's sections and validates
the whole once where it enters."""
from __future__ import annotations

import math
from typing import Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from .surrogates import DEFAULT_CANDIDATES, METAMODELS, REFIT_MODES, REGIME_READINGS


class Section(BaseModel):
    """A config section: unknown keys are errors, values frozen once validated."""

    model_config = ConfigDict(extra="forbid", frozen=True)


_Section = Section


class RunSection(_Section):
    name: Optional[str] = None  # run folder under data_dir; default: the config file's stem
    data_dir: str = "data"
    jobs: int = Field(2, ge=1)  # stages `isu run` / `make all` runs side by side when their inputs are ready
    #: The run folder (under data_dir) of a companion study over the same design space: the stages that
    #: declare companion inputs (:attr:`pipeline.graph.Node.companion`) read its artifacts when they are
    #: there and whole (the ISU's sinusoid and terrain studies name each other). None: no companion.
    companion: Optional[str] = None

    @model_validator(mode="after")
    def _companion_elsewhere(self):
        if self.companion is not None and self.companion == self.name:
            raise ValueError(f"run.companion={self.companion!r} names this run itself; "
                             "allowed: another study's run folder under data_dir, or null")
        return self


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
    # the metamodels' inputs: the problem's features of a design where it names them (the quantities the model
    # depends on it through: the ISU's L1, L3, Dz sqrt(n / 2), Dd), or the design variables themselves
    inputs: Literal["features", "design"] = "features"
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
    # NSGA-II runs pooled (pipeline.moo.nsga.pooled_nsga2): the first from the given start, the others from random
    # populations (seeds seed + 1, ...); one run misses a branch of the front about half the time
    restarts: int = Field(3, ge=1)
    n_jobs: int = Field(2, ge=1)  # processes the pooled runs share (not in the lineage: same results)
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
    # last, within max_designs (kept from final_designs, as gap_designs): a compass search on the full model from the verified
    # front's extremes and its knee, each step kept when it adds hypervolume (pipeline.moo.walk); 0: off
    anchor_designs: int = Field(40, ge=0)
    # kept from max_designs for the very last, after the walk (what it leaves, up to this many): the designs
    # halfway across the largest gaps of the verified front, in the model's inputs (pipeline.moo.gaps); 0: off
    gap_designs: int = Field(0, ge=0)
    # the walker from the extreme of an objective that is the largest of per-condition parts (the ISU's f2) also
    # plans a trust-region minimax step on linear models of the parts (pipeline.moo.minimax), along the kink
    walk_minimax: bool = False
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
