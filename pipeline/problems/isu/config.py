"""The config sections of the ISU problems (``model``, ``study``, ``design_space``, ``trajectories``, ``terrain``).

Validated where the config enters (:func:`pipeline.config.parse_config`), like
every other section; the keys, defaults and checks of ``configs/paper.yaml``'s
ISU sections are here, in the order of the file.
"""
from __future__ import annotations

import difflib
import math
from typing import Literal

from pydantic import Field, field_validator, model_validator

from ...sections import Section as _Section
from ...model.parameters import (CHARGE_CHOICES, CHECK_VALVE_CHOICES, DESIGN_VARIABLES, EOS_CHOICES,
                                 ISUParameters, temperature_problem)
from ...model.ride import RideSettings
from ...model.study import ORBIT_CHOICES, StudySettings


def _in_model_range(temperatures_C):
    for T in temperatures_C:
        why = temperature_problem(T)
        if why:
            raise ValueError(f"temperature {T}: {why}")
    return temperatures_C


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


class TrajectoriesSection(_Section):
    """The baseline runs the report's figures draw (Figs. 7-12)."""

    amplitude_m: float = Field(0.2, gt=0)  # Figs. 10-11 of the paper use 0.2 m
    frequency_Hz: float = Field(3.0, gt=0)
    temperatures_C: list[float] = Field(default_factory=lambda: [20.0, 120.0], min_length=1)

    @field_validator("temperatures_C")
    @classmethod
    def _model_temperatures(cls, v):
        return _in_model_range(v)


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
        from ...model.terrain import TerrainStudySettings

        own = dict(road_class=self.road_class, speeds=self.speeds_m_s, temperatures_C=self.temperatures_C,
                   seeds=self.seeds, robustness_weight=self.robustness_weight, deviation=self.deviation,
                   L2_min=self.L2_min_m, L2_max=self.L2_max_m, limit_class=self.limit_class, limit=self.limit_m_s2,
                   limit_speeds=self.limit_speeds_m_s, limit_temperature_C=self.limit_temperature_C)
        own.update({k: v for k, v in changes.items() if v is not None})
        return TerrainStudySettings(**own)

    def numerics(self):
        """The runs' numerical settings (:class:`~.model.terrain.TerrainSettings`)."""
        from ...model.terrain import TerrainSettings

        return TerrainSettings(sample_rate=self.sample_rate_Hz, samples_per_step=self.samples_per_step,
                               t_settle=self.t_settle_s, t_window=self.t_window_s, start=self.start)


