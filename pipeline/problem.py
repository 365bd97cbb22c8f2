"""The seam between the stages and a model: what the stages know of a study's problem.

A *problem* is a design space, the conditions it is run at, a batch evaluation
on the full model, the responses a metamodel is fitted to (the objectives and
the constraint responses), its constraints as data, exact derived quantities
(closed forms of the design, never a metamodel), and reference designs. The
stages (:mod:`pipeline.stages`) use a :class:`Problem` and nothing else of a
model; the paper's study is one implementation (:mod:`pipeline.problems.isu`),
and adding a study is one package under :mod:`pipeline.problems` and one config
(README, "Where to add things").

Conventions
-----------
- Designs are arrays of shape (n, d) in natural units, columns in
  ``space.names`` order; integer variables hold integral values.
- Every objective is minimised.
- A constraint is a :class:`Limit` on a response (predicted by a metamodel in
  the optimizer, checked on the full model) or on a derived quantity (exact
  everywhere).
- ``evaluate`` never returns a silent NaN: a design the model cannot represent
  has ``status`` "failed" with a ``reason`` and a ``message``.
- A problem whose model depends on the designs only through fewer quantities
  than its variables may name them as ``features`` (:class:`Features`): the
  metamodels are then fitted on those (``fit.inputs``), the design space the
  optimizer searches and the user reads stays the variables. The ISU's
  orifices enter the model only as their total area (MODEL.md Eq. 31: n Cz
  A_z), so its metamodels see L1, L3, the diameter of two orifices of that
  area and Dd.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Mapping, Optional, Protocol, Sequence, runtime_checkable

import numpy as np
import pandas as pd


@dataclass(frozen=True)
class Variable:
    """One design variable: bounds in natural units, display label and the factor to its label's unit."""

    name: str
    lower: float
    upper: float
    unit: str = "-"
    integer: bool = False
    label: Optional[str] = None  # e.g. "Dz [mm]"; default "name [unit]"
    scale: float = 1.0  # natural unit -> the label's unit (1e3 for m -> mm)

    def __post_init__(self):
        if not self.lower < self.upper:
            raise ValueError(f"{self.name}: lower bound {self.lower} must be below upper bound {self.upper}")


class DesignSpace:
    """The box of design variables, some of them integer.

    Attributes
    ----------
    names : tuple of str
    lower, upper : ndarray, shape (d,)
    integer : ndarray of bool, shape (d,)
        Integer mask.
    integer_names : tuple of str
    units, labels : tuple of str
    scales : ndarray, shape (d,)
        Factors from natural units to the labels' units.
    """

    def __init__(self, variables: Sequence[Variable]):
        if not variables:
            raise ValueError("a design space needs at least one variable")
        names = [v.name for v in variables]
        if len(set(names)) != len(names):
            raise ValueError(f"design variables {names}: each name once")
        self.variables = tuple(variables)
        self.names = tuple(names)
        self.lower = np.array([v.lower for v in variables], dtype=float)
        self.upper = np.array([v.upper for v in variables], dtype=float)
        self.integer = np.array([v.integer for v in variables], dtype=bool)
        self.integer_names = tuple(v.name for v in variables if v.integer)
        self.units = tuple(v.unit for v in variables)
        self.labels = tuple(v.label or f"{v.name} [{v.unit}]" for v in variables)
        self.scales = np.array([v.scale for v in variables], dtype=float)

    def __len__(self):
        return len(self.names)

    def to_unit(self, X):
        """Designs scaled to the unit cube."""
        return (np.asarray(X, dtype=float) - self.lower) / (self.upper - self.lower)

    def from_unit(self, U):
        """Unit-cube points in natural units (integers not rounded)."""
        return self.lower + np.asarray(U, dtype=float) * (self.upper - self.lower)

    def array(self, table) -> np.ndarray:
        """Designs of a table (DataFrame or mapping of columns, or one record) as an array (n, d)."""
        if isinstance(table, Mapping) and not isinstance(table, pd.DataFrame):
            table = pd.DataFrame([table]) if np.ndim(next(iter(table.values()))) == 0 else pd.DataFrame(table)
        missing = [k for k in self.names if k not in table]
        if missing:
            raise KeyError(f"designs lack the variables {', '.join(missing)} (need {', '.join(self.names)})")
        return np.column_stack([np.asarray(table[k], dtype=float) for k in self.names])

    def frame(self, X) -> pd.DataFrame:
        """Designs as a table, the integer variables as int64."""
        df = pd.DataFrame(np.atleast_2d(np.asarray(X, dtype=float)), columns=list(self.names))
        for k in self.integer_names:
            df[k] = df[k].round().astype(np.int64)
        return df

    def record(self, row) -> dict:
        """One design as a JSON-able dict: floats, integers as int."""
        return {k: (int(round(float(row[k]))) if k in self.integer_names else float(row[k])) for k in self.names}


@dataclass(frozen=True)
class Response:
    """A per-design response of the full model that a metamodel may be fitted to."""

    name: str
    unit: str
    label: str = ""
    tex: str = ""
    description: str = ""


@dataclass(frozen=True)
class Limit:
    """A constraint ``lower <= quantity <= upper`` (either side may be None).

    ``exact``: the quantity is derived from the design in closed form
    (:meth:`Problem.derived`), so the optimizer computes it instead of
    predicting it; otherwise it is a response with a metamodel.
    """

    name: str
    lower: Optional[float] = None
    upper: Optional[float] = None
    unit: str = "-"
    exact: bool = False
    description: str = ""
    key: Optional[str] = None  # its name in records (the optimum's constraints); default: ``name``
    method: str = ""  # how an exact quantity is computed (named in records)

    def __post_init__(self):
        if self.key is None:
            object.__setattr__(self, "key", self.name)
        if self.lower is None and self.upper is None:
            raise ValueError(f"limit on {self.name}: give a lower or an upper bound")
        if self.lower is not None and self.upper is not None and not self.lower < self.upper:
            raise ValueError(f"limit on {self.name}: lower {self.lower} must be below upper {self.upper}")

    @property
    def scale(self) -> float:
        """A positive scale of the quantity: the span between the bounds, else the bound's magnitude."""
        if self.lower is not None and self.upper is not None:
            return float(self.upper - self.lower)
        bound = self.upper if self.upper is not None else self.lower
        return max(abs(float(bound)), 1e-12)

    def scaled(self, values) -> np.ndarray:
        """The constraint as columns ``G <= 0`` (one per bound given), divided by :attr:`scale`."""
        v = np.asarray(values, dtype=float)
        cols = []
        if self.lower is not None:
            cols.append((self.lower - v) / self.scale)
        if self.upper is not None:
            cols.append((v - self.upper) / self.scale)
        return np.column_stack(cols)

    def holds(self, values) -> np.ndarray:
        """Whether each value meets the limit (False for NaN)."""
        v = np.asarray(values, dtype=float)
        with np.errstate(invalid="ignore"):
            ok = np.isfinite(v)
            if self.lower is not None:
                ok &= v >= self.lower
            if self.upper is not None:
                ok &= v <= self.upper
        return ok

    def text(self) -> str:
        """``0.13 <= L2 <= 0.19 m`` and the like."""
        lo = f"{self.lower:g} <= " if self.lower is not None else ""
        hi = f" <= {self.upper:g}" if self.upper is not None else ""
        return f"{lo}{self.name}{hi} {self.unit}".strip()


@dataclass(frozen=True)
class Composition:
    """How a response is made of per-condition values of the responses table.

    ``prefix`` names the per-condition columns (``prefix + label`` for each of
    :meth:`Problem.condition_labels`), ``function`` maps their values (n, k)
    to the response (n,). A regime metamodel fits the per-condition values and
    composes them (:mod:`pipeline.surrogates.regime`).
    """

    response: str
    prefix: str
    function: Callable[[np.ndarray], np.ndarray] = field(compare=False)

    def __call__(self, values):
        return np.asarray(self.function(np.asarray(values, dtype=float)), dtype=float)


@dataclass(frozen=True)
class Features:
    """Quantities of a design that the full model depends on it only through: the metamodels' inputs.

    ``function`` maps designs (n, d) in natural units to features (n, k)
    (picklable: a module-level class or function, as stored metamodels keep
    it); ``lower`` / ``upper`` bound each feature over the design space (the
    metamodels scale their inputs to the unit cube with them).
    """

    names: tuple
    lower: tuple
    upper: tuple
    function: Callable[[np.ndarray], np.ndarray] = field(compare=False)
    description: str = ""

    def __post_init__(self):
        if not len(self.names) == len(self.lower) == len(self.upper):
            raise ValueError(f"features {self.names}: one lower and one upper bound each")
        for k, lo, hi in zip(self.names, self.lower, self.upper):
            if not lo < hi:
                raise ValueError(f"feature {k}: lower bound {lo} must be below upper bound {hi}")

    def __call__(self, X):
        X = np.atleast_2d(np.asarray(X, dtype=float))
        Z = np.asarray(self.function(X), dtype=float)
        if Z.shape != (len(X), len(self.names)):
            raise ValueError(f"features {self.names} of {len(X)} designs: got shape {Z.shape}")
        return Z


@dataclass
class Evaluation:
    """What :meth:`Problem.evaluate` returns for a batch.

    ``responses``: one row per design: ``sample_id``, the design variables, the
    derived quantities, ``status`` ("ok" / "failed"), ``reason``, ``message``,
    every response of :attr:`Problem.responses`, per-condition columns, and
    ``feasible``. ``details``: the problem's per-condition table (the ISU: one
    row per design x condition x steady state), stored beside it.
    """

    responses: pd.DataFrame
    details: pd.DataFrame


@runtime_checkable
class Problem(Protocol):
    """What a study's problem gives the stages (see the module docstring)."""

    #: The config's ``problem`` name.
    name: str
    #: The design variables.
    space: DesignSpace
    #: Minimised responses, in order (their names are the responses table's columns).
    objectives: tuple
    #: Every response a metamodel is fitted to: the objectives, then constraint responses.
    responses: tuple
    #: Constraints on responses and on derived quantities.
    limits: tuple
    #: Names of the exact derived quantities (columns of every design table).
    derived_names: tuple
    #: Named reference designs (``baseline`` at least): name -> dict of variable values.
    references: Mapping

    def derived(self, X) -> dict:
        """Exact derived quantities of designs X: name -> array (n,)."""

    def condition_labels(self) -> list:
        """One label per condition, used in per-condition column names."""

    def composition(self, response: str) -> Optional[Composition]:
        """How ``response`` is composed of per-condition values, or None."""

    def evaluate(self, X, sample_ids, verify=False) -> Evaluation:
        """The full model on a batch of designs (picklable, run in a worker); ``verify``: the verify stage's
        batch, to which a problem may add its ``verify_columns`` (the ISU: both readings from one run)."""


def problem_features(problem) -> Optional[Features]:
    """The problem's :class:`Features` (the metamodels' inputs), or None when it names none."""
    return getattr(problem, "features", None)


def objective_names(problem) -> tuple:
    """Names of the problem's objectives, in order."""
    return tuple(o.name for o in problem.objectives)


def response_names(problem) -> tuple:
    """Names of every response a metamodel is fitted to."""
    return tuple(r.name for r in problem.responses)


def modelled_limits(problem) -> tuple:
    """The limits on responses (predicted by a metamodel in the optimizer)."""
    return tuple(lim for lim in problem.limits if not lim.exact)


def exact_limits(problem) -> tuple:
    """The limits on derived quantities (exact everywhere)."""
    return tuple(lim for lim in problem.limits if lim.exact)


def exact_ok(problem, X) -> np.ndarray:
    """Whether designs X meet every exact limit (bool (n,))."""
    X = np.atleast_2d(np.asarray(X, dtype=float))
    ok = np.ones(len(X), dtype=bool)
    limits = exact_limits(problem)
    if limits:
        d = problem.derived(X)
        for lim in limits:
            ok &= lim.holds(d[lim.name])
    return ok


def design_table(problem, X, sample_ids=None) -> pd.DataFrame:
    """Designs as a table: ``sample_id`` (when given), the variables and the derived quantities."""
    df = problem.space.frame(X)
    if sample_ids is not None:
        df.insert(0, "sample_id", np.asarray(sample_ids, dtype=np.int64))
    for name, values in problem.derived(problem.space.array(df)).items():
        df[name] = np.asarray(values, dtype=float)
    return df
