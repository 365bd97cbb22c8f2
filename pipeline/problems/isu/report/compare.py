"""The comparison of this run with every number the paper reports (``MODEL.md`` section 8).

A declarative list of :class:`Row` over :mod:`pipeline.problems.isu.paper`: per row the
quantity, the paper's value, how ours is read from the run, and the reason
text when the two differ. :func:`comparison_table` evaluates the list; a row
whose value of ours is within the tolerance reads "agrees ...".
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, partial
from typing import Callable, Optional, Union

import numpy as np
import pandas as pd

from .. import paper
from ....model.parameters import BASELINE_DESIGN, DESIGN_VARIABLES
from ....model.study import crank_length_of
from .model_figures import KN, stop_note
from ....report.format import finite, fmt
from .tables import conditions_note, objective, role, selected_note, selected_test_row, stop_contacts

AGREE_RTOL = 0.01  # |ours - paper| / |paper| below this reads "agrees"
AGREE_ATOL_PP = 1.0  # ... and for quantities in percent, |ours - paper| below this many percentage points
BOUND_RTOL = 1e-6  # a design variable this close (relative to its range) to a bound sits on it
AMPLITUDE_ATOL = 1e-12  # [m] two amplitudes this close are the same setting
COLUMNS = ["quantity", "ours", "paper", "difference", "reason"]


class Run:
    """What the rows read: the run's artifacts, the baseline trajectories and the model context."""

    def __init__(self, inputs, runs, ctx):
        self.inputs, self.runs, self.ctx = inputs, runs, ctx
        self.cfg, self.params = ctx.config, ctx.params
        self.amp = self.cfg.study.amplitude_m
        ver = inputs["verification.csv"]
        self.base, self.opt, self.pap = (role(ver, r) for r in ("baseline", "optimum", "paper_optimum"))
        self.optimum = inputs["optimum.json"]
        # Table 2 is the metamodel's error at the optimum it found: our metamodels' last proposal
        has_proposal = (ver["role"] == "proposal").any()
        self.prop = role(ver, "proposal") if has_proposal else self.opt
        self.proposal = self.optimum.get("proposal") or self.optimum
        self.conditions = conditions_note(ctx.study.conditions)

    def study(self, T):
        """The Fig. 12 run at T, or an empty dict when the run has no such temperature."""
        return self.runs["study"].get(T, {})

    @cached_property
    def opt_missing(self):
        return None if self.opt["status"] == "ok" else f"our optimum failed on the full model: {self.opt['message']}"

    @cached_property
    def prop_missing(self):
        return (None if self.prop["status"] == "ok"
                else f"the metamodels' proposal failed on the full model: {self.prop['message']}")

    @cached_property
    def base_missing(self):
        return (None if self.base["status"] == "ok"
                else f"the baseline failed on the full model: {self.base['message']}")

    @cached_property
    def amp_reason(self):
        """Why the baseline's Fig. 12 numbers differ: the amplitude, or the stops at the reproducing one."""
        need = paper.FIG12_AMPLITUDE_REPRODUCING.value
        if abs(self.amp - need) > AMPLITUDE_ATOL:
            return (f"the amplitude: the paper's {paper.RMS_ACCELERATION[20.0].value:.2f} needs {need:g} m, "
                    f"this run uses {self.amp:g} m (MODEL.md section 7)")
        s20 = self.study(20.0)
        return (f"at {self.amp:g} m the baseline {stop_note(s20, self.params)} (a period-"
                f"{s20.get('orbit_periods')} orbit); the paper's model has no travel stops (MODEL.md sections 6-7)")

    @cached_property
    def peak_reason(self):
        need = paper.FIG12_AMPLITUDE_REPRODUCING.value
        if abs(self.amp - need) > AMPLITUDE_ATOL:
            return (f"the amplitude: the paper's Fig. 12 values need {need:g} m, this run uses {self.amp:g} m "
                    "(MODEL.md section 7)")
        return self.amp_reason

    @cached_property
    def sweep(self):
        return [self.runs["sweep"][T] for T in self.runs["temperatures"]]

    @cached_property
    def t2_reason(self):
        return (f"a different optimum design, on our model over {self.conditions}; the paper's optimum on our "
                f"model gives f1 {fmt(self.pap['f1'])} {objective('f1').unit}, f2 {fmt(self.pap['f2'])} "
                f"{objective('f2').unit}")

    @cached_property
    def pap_reason(self):
        text = f"on our model over {self.conditions}"
        contact = stop_contacts(self.inputs["verification_conditions.csv"], "paper_optimum", self.params)
        if contact:
            text += f"; started from rest it rides a travel stop at {contact} (MODEL.md section 7)"
        return text

    @cached_property
    def pap_missing(self):
        return (None if self.pap["status"] == "ok"
                else f"the paper's optimum failed on our full model: {self.pap['message']}")


def _none(run):
    return None


def _empty(run):
    return ""


@dataclass(frozen=True)
class Row:
    """One number of the paper and how this run's counterpart is read.

    Attributes
    ----------
    quantity : str or callable(Run) -> str
        The row's name, with its unit and the paper's table or figure.
    paper : Reported or float
        The paper's value (a float for a value derived from its numbers).
    ours : callable(Run) -> float
    reason : callable(Run) -> str
        Why the two differ; replaced by "agrees ..." within the tolerance.
    atol : float, optional
        Agreement within this absolute difference (percentage points for a
        percentage); default relative, :data:`AGREE_RTOL`.
    missing : callable(Run) -> str or None
        The reason when ours is not available (a failed design).
    scale : float
        Applied to ours and the paper's value (e.g. N -> kN).
    agreed : str
        Appended to "agrees ...".
    notes : callable(Run) -> str
        Appended to the reason in any case.
    """

    quantity: Union[str, Callable]
    paper: Union[paper.Reported, float]
    ours: Callable
    reason: Callable
    atol: Optional[float] = None
    missing: Callable = _none
    scale: float = 1.0
    agreed: str = ""
    notes: Callable = _empty

    def evaluate(self, run):
        """The row as a dict of :data:`COLUMNS`."""
        theirs = (self.paper.value if isinstance(self.paper, paper.Reported) else self.paper) * self.scale
        ours = self.ours(run)
        ours = float(ours) * self.scale if finite(ours) else np.nan
        diff = ours - theirs if np.isfinite(ours) else np.nan
        if np.isnan(ours):
            reason = self.missing(run) or "not available in this run"
        elif self.atol is not None and abs(diff) <= self.atol:
            reason = f"agrees within {self.atol:g} percentage point{'s' if self.atol != 1 else ''}" + self.agreed
        elif self.atol is None and abs(diff) <= AGREE_RTOL * abs(theirs):
            reason = f"agrees within {AGREE_RTOL:.0%}" + self.agreed
        else:
            reason = self.reason(run)
        if np.isfinite(ours):
            reason += self.notes(run)
        quantity = self.quantity(run) if callable(self.quantity) else self.quantity
        return {"quantity": quantity, "ours": ours, "paper": float(theirs), "difference": diff, "reason": reason}


# ---------------------------------------------------------------------------
# How ours and the reasons are read, where a lambda would not fit on a line.

def _rms_120_reason(run):
    with np.errstate(divide="ignore", invalid="ignore"):
        rise = (np.float64(run.study(120.0).get("rms_acceleration", np.nan))
                / np.float64(run.study(20.0).get("rms_acceleration", np.nan)) - 1) * 100
    return (f"{run.amp_reason}; the paper's RMS rises {paper.rms_rise_percent():.1f} % from 20 to 120 degC, ours "
            f"changes {rise:+.2f} % (charge rule '{run.params.charge}', MODEL.md section 8)")


def _peak_side_force(run):
    return max((r["max_side_force"] for r in run.sweep if finite(r["max_side_force"])), default=np.nan)


def _sweep_quantity(run):
    return (f"baseline peak side force, {run.runs['sweep_amplitude']:g} m, {run.runs['sweep_frequency']:g} Hz "
            f"[kN] ({paper.PEAK_SIDE_FORCE.source}, '{paper.PEAK_SIDE_FORCE.wording}')")


def _side_force_reason(run):
    return (f"the paper gives only '{paper.PEAK_SIDE_FORCE.wording}' read off its {paper.PEAK_SIDE_FORCE.source}; "
            f"ours is the peak over the steady-state window, where the baseline {stop_note(run.sweep[0], run.params)} "
            "(the paper has no stops)")


def _l2_reason(run):
    overrides = ", ".join(sorted(run.cfg.model.parameters)) or "none"
    return (f"the equilibrium formula of MODEL.md section 2 on this run's parameters (overrides of Table A1: "
            f"{overrides})")


def _design_reason(k, run):
    j = DESIGN_VARIABLES.index(k)
    lo, hi = run.ctx.lower[j], run.ctx.upper[j]
    text = "our optimum is found on our bounds and our model; the paper's search space is not given"
    if not lo <= paper.OPTIMUM_DESIGN[k] <= hi:
        text += f" (the paper's value lies outside our bounds {lo:g}-{hi:g})"
    return text


def _bound_notes(k, run):
    j = DESIGN_VARIABLES.index(k)
    lo, hi = run.ctx.lower[j], run.ctx.upper[j]
    ours = float(run.optimum["design"][k])
    return "".join(f"; ours sits on the {side} bound {b:g} of our design space"
                   for b, side in ((lo, "lower"), (hi, "upper")) if k != "n" and abs(ours - b) <= BOUND_RTOL * (hi - lo))


def _change_reason(r, run):
    unit = objective(r).unit
    return (f"relative to our baseline ({r} {fmt(run.base[r])} {unit} at {run.amp:g} m); the paper's Table 2 and "
            f"Fig. 15 imply a baseline {r} of {fmt(paper.implied_baseline(r))} {unit}")


def _implied_reason(r, run):
    if r != "f2":
        return f"this run's {run.conditions}; {run.amp_reason}"
    return (f"this run's {run.conditions}; the implied baseline side force {fmt(paper.implied_baseline('f2') * KN)} kN "
            f"matches Fig. 11's {paper.SINUSOID_AMPLITUDE.value:g} m, not {paper.FIG12_AMPLITUDE_STATED.value:g} m")


def _test_value(r, column, run):
    v = selected_test_row(run.inputs["validation.csv"], r)
    return v[column] if v is not None else np.nan


def _sobol_share(r, k, run):
    sob = run.inputs["sobol.csv"]
    s = sob[(sob["response"] == r) & (sob["variable"] == k)]
    return float(s["share_percent"].iloc[0]) if len(s) else np.nan


def _sobol_reason(r, k, run):
    bounds = ", ".join(f"{v} {run.ctx.lower[j]:g}-{run.ctx.upper[j]:g}" for j, v in enumerate(DESIGN_VARIABLES))
    text = (f"indices of our metamodel on our bounds ({bounds}), share = S_Ti / sum_j S_Tj; the paper gives neither "
            "its bounds nor how it turns indices into shares")
    sob = run.inputs["sobol.csv"]
    s = sob[(sob["response"] == r) & (sob["variable"] == k)]
    if len(s) and not bool(s["distinguishable"].iloc[0]):
        text += "; our index is not distinguishable from zero"
    return text


# ---------------------------------------------------------------------------
# The rows, in the order of the table.

OBJECTIVE_NAMES = tuple(paper.IMPROVEMENT)  # the paper's two objectives, "f1" and "f2"
TABLE2_NAMES = {"f1": "f1", "f2": "f2 = max |F_cs|"}  # how Table 2 names them


def _fig12_rows():
    rms, peak, f = paper.RMS_ACCELERATION, paper.PEAK_ACCELERATION, paper.SINUSOID_FREQUENCY.value
    return [
        Row(f"baseline RMS acceleration, 20 degC, {f:g} Hz [m/s^2] ({rms[20.0].source})", rms[20.0],
            lambda run: run.study(20.0).get("rms_acceleration"), lambda run: run.amp_reason),
        Row(f"baseline RMS acceleration, 120 degC, {f:g} Hz [m/s^2] ({rms[120.0].source})", rms[120.0],
            lambda run: run.study(120.0).get("rms_acceleration"), _rms_120_reason),
        Row(f"baseline peak acceleration, 20 degC, {f:g} Hz [m/s^2] ({peak.source}, '{peak.wording}')", peak,
            lambda run: run.study(20.0).get("peak_acceleration"), lambda run: run.peak_reason),
        Row(_sweep_quantity, paper.PEAK_SIDE_FORCE, _peak_side_force, _side_force_reason, scale=KN),
        Row("baseline crank length L2 [m] (equilibrium formula)", paper.BASELINE_L2,
            lambda run: crank_length_of(BASELINE_DESIGN, run.params)[0], _l2_reason),
    ]


def _table1_rows():
    return [Row(f"optimum {k} [{'-' if k == 'n' else 'm'}] ({paper.OPTIMUM_SOURCE})", float(paper.OPTIMUM_DESIGN[k]),
                partial(lambda k, run: run.optimum["design"][k], k), partial(_design_reason, k),
                agreed=", found independently on our bounds and our model", notes=partial(_bound_notes, k))
            for k in DESIGN_VARIABLES]


def _table2_rows():
    rows = []
    for r in OBJECTIVE_NAMES:
        unit, name = objective(r).unit, TABLE2_NAMES[r]
        rows += [Row(f"optimum {name}, metamodel predicted [{unit}] (Table 2)", paper.TABLE2[f"{r}_pred"],
                     partial(lambda r, run: run.proposal[f"{r}_pred"], r), lambda run: run.t2_reason),
                 Row(f"optimum {name}, verified on the full model [{unit}] (Table 2)", paper.TABLE2[r],
                     partial(lambda r, run: run.prop[r], r), lambda run: run.t2_reason,
                     missing=lambda run: run.prop_missing)]
    rows += [Row(f"optimum {r}: relative error of the metamodel [%] (Table 2, '{paper.TABLE2_MAX_ERROR.wording}')",
                 paper.table2_error_percent(r), partial(lambda r, run: 100 * run.prop[f"rel_error_{r}"], r),
                 partial(lambda r, run: f"our metamodels at their last proposal, predicted before it was simulated "
                                        f"({selected_note(run.inputs['validation.csv'], r)})", r),
                 atol=AGREE_ATOL_PP, missing=lambda run: run.prop_missing) for r in OBJECTIVE_NAMES]
    return rows


def _fig15_rows():
    rows = [Row(f"change of {r}, optimum vs baseline, full model [%] ({paper.IMPROVEMENT[r].source})",
                paper.IMPROVEMENT[r], partial(lambda r, run: -run.opt[f"improvement_{r}_percent"], r),
                partial(_change_reason, r), atol=AGREE_ATOL_PP,
                missing=lambda run: run.opt_missing or run.base_missing) for r in OBJECTIVE_NAMES]
    rows += [Row(f"baseline {r} on the full model [{objective(r).unit}] (implied by Table 2 and Fig. 15)",
                 paper.implied_baseline(r), partial(lambda r, run: run.base[r], r), partial(_implied_reason, r),
                 missing=lambda run: run.base_missing) for r in OBJECTIVE_NAMES]
    rows += [Row(f"the paper's optimum on our full model: {r} [{objective(r).unit}] (Table 2 verified)",
                 paper.TABLE2[r], partial(lambda r, run: run.pap[r], r), lambda run: run.pap_reason,
                 missing=lambda run: run.pap_missing) for r in OBJECTIVE_NAMES]
    return rows


def _fig14_rows():
    rows = []
    for r in OBJECTIVE_NAMES:
        note = partial(lambda r, run: selected_note(run.inputs["validation.csv"], r), r)
        rows += [Row(f"metamodel R^2 of {r}, test (Fig. 14)", paper.R2[r], partial(_test_value, r, "r2"),
                     partial(lambda note, run: f"{note(run)}; the paper: {paper.METAMODEL_NAME} on its "
                                               f"{paper.DOE_SIZE.value}-point DOE of its model", note)),
                 Row(f"metamodel test RMSE of {r} [{objective(r).unit}] (Section 4.3)", paper.TEST_RMSE[r],
                     partial(_test_value, r, "rmse"),
                     partial(lambda note, run: f"{note(run)}; the objectives' scale differs (see the baseline rows)",
                             note))]
    return rows


def _fig13_rows():
    return [Row(f"Sobol share of {k} for {r} [%] ({paper.SOBOL_SOURCE})", paper.SOBOL_SHARES[r][k],
                partial(_sobol_share, r, k), partial(_sobol_reason, r, k), atol=AGREE_ATOL_PP)
            for r in OBJECTIVE_NAMES for k in DESIGN_VARIABLES]


ROWS = (*_fig12_rows(), *_table1_rows(), *_table2_rows(), *_fig15_rows(), *_fig14_rows(), *_fig13_rows())


def comparison_table(inputs, runs, ctx):
    """One row per number the paper reports: quantity, ours, paper, difference, reason.

    Parameters
    ----------
    inputs : dict
        The run's artifacts by file name (``verification.csv``, ``optimum.json``, ...).
    runs : dict
        The baseline trajectories (:func:`pipeline.problems.isu.trajectories.as_runs`).
    ctx : ModelContext
    """
    run = Run(inputs, runs, ctx)
    return pd.DataFrame([row.evaluate(run) for row in ROWS], columns=COLUMNS)


def comparison_display(comp):
    """The comparison with a relative difference (blank for quantities that are percentages)."""
    d = comp.copy()
    in_percent = d["quantity"].str.contains("[%]", regex=False)
    rel = np.where((d["paper"] != 0) & ~in_percent, d["difference"] / d["paper"].abs() * 100, np.nan)
    d.insert(4, "difference [%]", rel)
    return d
