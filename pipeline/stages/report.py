"""Stage 8: the report of one run (figures, tables, Markdown and HTML).

Reproduces the paper's Figs. 7-15 and Tables 1-2 from the run's artifacts and
a handful of baseline trajectories of the full model, and compares every
number the paper reports (``MODEL.md`` section 8) with ours, with a one-line
reason where they differ.

The HTML is self-contained: the figures are embedded as base64 PNG data URIs,
the CSS is inline, nothing is loaded from elsewhere, so it opens from disk.
It is written by hand (string templates, :func:`html.escape`), without a
template engine.
"""
from __future__ import annotations

import base64
import html
import io
import math
import re
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import yaml

from ..model.parameters import BASELINE_DESIGN, DESIGN_VARIABLES, PAPER_OPTIMUM_DESIGN
from ..model.study import crank_length_of
from . import report_figures as rf

CITATION = ("Sun, D.; Chang, M.; Kim, J. Robust Bi-Objective Optimization and Dynamic Modeling of Hydropneumatic "
            "Suspension Unit Considering Real Gas Effects. Appl. Sci. 2025, 15, 6789.")
DOI_URL = "https://doi.org/10.3390/app15126789"

# The paper's reported numbers (MODEL.md section 8).
PAPER_BASELINE_L2 = 0.12991  # [m], equilibrium formula at the baseline
PAPER_TABLE2 = {"f1_pred": 25.46, "f1": 25.50, "f2_pred": 6936.84, "f2": 7096.00}
PAPER_TEST_RMSE = {"f1": 0.1454, "f2": 128.3}  # Section 4.3 [m/s^2], [N]
PAPER_DOE_SIZE = 380
PAPER_AMPLITUDE_FIG12 = 0.2  # [m]: the amplitude the paper's Fig. 12 RMS needs (MODEL.md section 7)

AGREE_RTOL = 0.01  # |ours - paper| / |paper| below this reads "agrees"
AGREE_ATOL_PP = 1.0  # ... and for quantities in percent, |ours - paper| below this many percentage points
BOUND_RTOL = 1e-6  # a design variable this close (relative to its range) to a bound sits on it
STAGE_ORDER = ("sample", "simulate", "fit", "sensitivity", "optimize", "verify", "report")

FIGURE_CAPTIONS = {
    "fig07_gas_pressure.png": "Paper Fig. 7. Gas pressure of the baseline against wheel travel for the ideal gas "
                              "(isothermal, adiabatic), Beattie-Bridgeman (the paper's real gas) and the reference "
                              "equation of state of nitrogen (ours, beyond the paper), at 20 and 120 degC.",
    "fig08_wheel_force.png": "Paper Fig. 8. Static wheel spring force of the baseline against wheel travel at 20 "
                             "and 120 degC (the run's equation of state and charge rule).",
    "fig10_damping_force.png": "Paper Fig. 10. Damping force at the piston (F_c) and at the wheel (F_wc = F_c G) "
                               "along the steady-state sinusoid at the report's trajectory amplitude and "
                               "frequency, baseline, 20 degC.",
    "fig11_side_force.png": "Paper Fig. 11. Side force on the cylinder wall along the same sinusoid at 20 and "
                            "120 degC (paper: peak approaching 40 kN).",
    "fig12_acceleration.png": "Paper Fig. 12. Body acceleration of the baseline over the steady-state window and "
                              "its RMS, at the study amplitude and 3 Hz (paper: RMS 36.981 / 38.856 m/s^2, peak "
                              "about 76 m/s^2).",
    "fig13_sobol.png": "Paper Fig. 13. Sobol sensitivity of the two objectives on the selected metamodels: shares "
                       "next to the paper's (top), first-order and total indices with their bootstrap confidence "
                       "intervals (bottom).",
    "fig14_metamodel.png": "Paper Fig. 14. Predicted against actual objective values of the selected metamodels "
                           "on the held-out test designs (grey: training designs).",
    "fig15_improvement.png": "Paper Fig. 15. Baseline and optimum objectives on the full model (log axis) and the "
                             "change in percent (right axis), next to the paper's -53.3 % and -81.4 %.",
    "pareto_front.png": "The Pareto front predicted by the metamodels and its verification on the full model, "
                        "with the baseline, the chosen optimum and the paper's optimum (both on our model).",
    "pareto_designs.png": "The design variables and the derived crank length L2 along the Pareto front, against "
                          "the predicted f1; dotted lines are the bounds of the design space, red ones the L2 limits.",
}


@dataclass
class ReportOutput:
    """What the report stage returns (the runner writes it under ``report/``).

    Attributes
    ----------
    figures : dict of str -> bytes
        PNG file name -> the PNG image (rendered once, embedded in the HTML as is).
    documents : dict of str -> str
        ``report.md`` and ``report.html``.
    tables : dict of str -> DataFrame
        CSV file name -> table (``comparison.csv``, ...).
    """

    figures: dict = field(default_factory=dict)
    documents: dict = field(default_factory=dict)
    tables: dict = field(default_factory=dict)


# ---------------------------------------------------------------------------
# Number formatting.

def fmt(v, sig=4):
    """A number for a table: ``sig`` significant digits, no exponent between 1e-3 and 1e6."""
    if v is None:
        return "–"
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        v = float(v)
        if not math.isfinite(v):
            return "–"
        if v == 0.0:
            return "0"
        mag = math.floor(math.log10(abs(v)))
        if mag < -3 or mag >= 6:
            return f"{v:.{sig - 1}e}"
        return f"{v:.{max(sig - 1 - mag, 0)}f}"
    return str(v)


def _is_num(v):
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


def _finite(v):
    return _is_num(v) and math.isfinite(float(v))


def _pct(v, digits=1):
    return "–" if not _finite(v) else f"{float(v) + 0.0:+.{digits}f} %"  # + 0.0: no "-0.0"


# ---------------------------------------------------------------------------
# Document blocks, rendered to Markdown and HTML.

@dataclass
class Table:
    frame: pd.DataFrame
    caption: str = ""
    formats: dict = field(default_factory=dict)  # column -> callable(value) -> str

    def cells(self):
        rows = []
        for rec in self.frame.itertuples(index=False):
            rows.append([self.formats.get(c, fmt)(v) for c, v in zip(self.frame.columns, rec)])
        return [str(c) for c in self.frame.columns], rows


@dataclass
class FigureBlock:
    name: str
    caption: str


def _md_cell(s):
    return str(s).replace("|", "\\|").replace("\n", " ")


def render_markdown(title, blocks):
    out = [f"# {title}", ""]
    for b in blocks:
        if isinstance(b, Table):
            head, rows = b.cells()
            if b.caption:
                out += [f"*{b.caption}*", ""]
            out.append("| " + " | ".join(_md_cell(h) for h in head) + " |")
            out.append("|" + "|".join("---" for _ in head) + "|")
            out += ["| " + " | ".join(_md_cell(c) for c in r) + " |" for r in rows]
            out.append("")
        elif isinstance(b, FigureBlock):
            out += [f"![{b.caption}]({b.name})", "", f"*{b.caption}*", ""]
        else:
            kind, text = b
            if kind == "h2":
                out += [f"## {text}", ""]
            elif kind == "pre":
                out += ["```yaml", text.rstrip("\n"), "```", ""]
            elif kind == "ul":
                out += [f"- {item}" for item in text] + [""]
            else:
                out += [text, ""]
    return "\n".join(out)


CSS = """
body { font-family: -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; max-width: 1180px; margin: 2em auto;
       padding: 0 1.2em; color: #1d1d1f; line-height: 1.45; }
h1 { font-size: 1.6em; border-bottom: 2px solid #2c6fbb; padding-bottom: .3em; }
h2 { font-size: 1.25em; margin-top: 2em; color: #1b4f8a; border-bottom: 1px solid #ddd; padding-bottom: .2em; }
p.cite { color: #555; font-style: italic; }
table { border-collapse: collapse; margin: .6em 0 1.4em; font-size: .88em; }
caption { caption-side: top; text-align: left; font-weight: 600; padding: .3em 0; color: #333; }
th, td { border: 1px solid #ccc; padding: .25em .6em; text-align: right; vertical-align: top; }
th { background: #eef3f9; }
td:first-child, th:first-child { text-align: left; }
td.text, th.text { text-align: left; }
tr:nth-child(even) td { background: #fafafa; }
figure { margin: 1.2em 0 2em; }
figure img { max-width: 100%; height: auto; border: 1px solid #e3e3e3; }
figcaption { font-size: .9em; color: #444; margin-top: .3em; }
pre { background: #f6f8fa; border: 1px solid #e1e4e8; padding: .8em; overflow-x: auto; font-size: .82em; }
"""


def _is_text_column(values):
    return any(not re.fullmatch(r"[+\-–]?[\d.,eE+\-]*( %)?|yes|no", v) for v in values)


def render_html(title, blocks, images):
    """The report as one self-contained HTML page; ``images`` maps figure names to PNG bytes."""
    e = html.escape
    out = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
           f"<title>{e(title)}</title>", f"<style>{CSS}</style>", "</head>", "<body>", f"<h1>{e(title)}</h1>"]
    for b in blocks:
        if isinstance(b, Table):
            head, rows = b.cells()
            text_cols = [_is_text_column([r[j] for r in rows]) for j in range(len(head))]
            out.append("<table>")
            if b.caption:
                out.append(f"<caption>{e(b.caption)}</caption>")
            out.append("<thead><tr>" + "".join(f'<th class="text">{e(h)}</th>' if t else f"<th>{e(h)}</th>"
                                               for h, t in zip(head, text_cols)) + "</tr></thead><tbody>")
            for r in rows:
                out.append("<tr>" + "".join(f'<td class="text">{e(c)}</td>' if t else f"<td>{e(c)}</td>"
                                            for c, t in zip(r, text_cols)) + "</tr>")
            out.append("</tbody></table>")
        elif isinstance(b, FigureBlock):
            data = base64.b64encode(images[b.name]).decode("ascii")
            out.append(f'<figure id="{e(b.name)}"><img src="data:image/png;base64,{data}" alt="{e(b.caption)}">'
                       f"<figcaption>{e(b.name)}: {e(b.caption)}</figcaption></figure>")
        else:
            kind, text = b
            if kind == "h2":
                out.append(f"<h2>{e(text)}</h2>")
            elif kind == "pre":
                out.append(f"<pre>{e(text)}</pre>")
            elif kind == "ul":
                out.append("<ul>" + "".join(f"<li>{e(item)}</li>" for item in text) + "</ul>")
            elif kind == "cite":
                out.append(f'<p class="cite">{e(text)} <a href="{DOI_URL}">{DOI_URL}</a></p>')
            else:
                out.append(f"<p>{e(text)}</p>")
    out += ["</body>", "</html>", ""]
    return "\n".join(out)


def figure_png(fig, dpi):
    """PNG bytes of a figure, saved the way the runner saves it."""
    buf = io.BytesIO()
    fig.savefig(buf, dpi=dpi, format="png", bbox_inches="tight")
    return buf.getvalue()


# ---------------------------------------------------------------------------
# Tables of the run.

def _role(verification, role):
    r = verification[verification["role"] == role]
    return r.iloc[0] if len(r) else None


def timings_table(manifest):
    t = manifest.get("timings", {})
    names = [s for s in STAGE_ORDER if s in t] + [s for s in t if s not in STAGE_ORDER]
    rows = [{"stage": s, "wall time [s]": float(t[s])} for s in names]
    rows.append({"stage": "total (recorded stages)", "wall time [s]": float(sum(t[s] for s in names))})
    return pd.DataFrame(rows)


def _reason(message):
    """A failure message without its run-specific time stamp, so equal causes group."""
    return re.sub(r"\s*\(t = [^)]*\)\s*$", "", str(message)).strip() or "(no message)"


def failure_tables(responses, simulations):
    """Failed designs by reason, and failed simulations by condition."""
    bad = simulations[simulations["status"] != "ok"].copy()
    bad["reason"] = bad["message"].map(_reason)
    by_reason = (bad.groupby("reason").agg(simulations=("sample_id", "size"), designs=("sample_id", "nunique"))
                 .reset_index().sort_values("simulations", ascending=False))
    cond = (simulations.assign(failed=simulations["status"] != "ok",
                               stop=simulations["stop_penetration"].fillna(0.0) > 0)
            .groupby(["temperature_C", "frequency_Hz", "amplitude_m"])
            .agg(simulations=("failed", "size"), failed=("failed", "sum"), on_a_stop=("stop", "sum"),
                 rms_median=("rms_acceleration", "median"), rms_max=("rms_acceleration", "max"))
            .reset_index())
    cond.columns = ["T [degC]", "f [Hz]", "A [m]", "simulations", "failed", "riding a stop",
                    "median RMS [m/s^2]", "max RMS [m/s^2]"]
    return by_reason.rename(columns={"simulations": "failed simulations", "designs": "designs"}), cond


def optimum_table(optimum, params):
    """Table 1 of the paper: variable, initial (baseline), optimal, change in %, paper's optimum."""
    rows = []
    base_L2 = float(crank_length_of(BASELINE_DESIGN, params)[0])
    paper_L2 = float(crank_length_of(PAPER_OPTIMUM_DESIGN, params)[0])
    for k in (*DESIGN_VARIABLES, "L2"):
        init = base_L2 if k == "L2" else BASELINE_DESIGN[k]
        opt = optimum["L2"] if k == "L2" else optimum["design"][k]
        opt = np.nan if opt is None else opt
        paper = paper_L2 if k == "L2" else PAPER_OPTIMUM_DESIGN[k]
        rows.append({"variable": rf.VARIABLE_LABELS[k].replace("[mm]", "[m]"), "initial (baseline)": init,
                     "optimal (ours)": opt, "change [%]": (opt - init) / init * 100.0,
                     "paper's optimum (Table 1)": paper, "paper's change [%]": (paper - init) / init * 100.0})
    return pd.DataFrame(rows, dtype=object)  # object: n stays an integer


def verification_table(verification):
    """Table 2 of the paper: objective, metamodel prediction, full model, relative error."""
    opt = _role(verification, "optimum")
    rows = []
    for r, label in (("f1", "f1 = mu_RMS + 3 sigma_RMS [m/s^2]"), ("f2", "f2 = max |F_cs| [N]"),
                     ("max_rms", "max RMS over the conditions [m/s^2]")):
        rows.append({"objective": label, "metamodel predicted": opt[f"{r}_pred"], "verification (full model)": opt[r],
                     "relative error [%]": 100.0 * opt[f"rel_error_{r}"] if f"rel_error_{r}" in opt else np.nan,
                     "paper predicted": PAPER_TABLE2.get(f"{r}_pred", np.nan),
                     "paper verified": PAPER_TABLE2.get(r, np.nan)})
    return pd.DataFrame(rows)


def roles_table(verification):
    """The verified designs other than the front: optimum, baseline, the paper's optimum."""
    rows = []
    for role in ("optimum", "baseline", "paper_optimum"):
        r = _role(verification, role)
        if r is None:
            continue
        rows.append({"design": role.replace("_", " "), "L2 [m]": r["L2"], "f1 [m/s^2]": r["f1"], "f2 [N]": r["f2"],
                     "max RMS [m/s^2]": r["max_rms"], "feasible": bool(r["feasible"]),
                     "f1 change [%]": -r["improvement_f1_percent"], "f2 change [%]": -r["improvement_f2_percent"],
                     "status": r["status"] if r["status"] == "ok" else f"{r['status']}: {r['message']}"})
    return pd.DataFrame(rows)


# ---------------------------------------------------------------------------
# The comparison against the paper.

def _row(quantity, ours, paper, reason, atol=None, missing=None):
    """One comparison row; ``reason`` is replaced by "agrees ..." when ours is within the tolerance.

    The tolerance is relative (:data:`AGREE_RTOL`) unless ``atol`` is given (in the quantity's unit, e.g.
    percentage points for a quantity that is itself a percentage).
    """
    ours = float(ours) if _finite(ours) else np.nan
    diff = ours - paper if np.isfinite(ours) else np.nan
    if np.isnan(ours):
        reason = missing or "not available in this run"
    elif atol is not None and abs(diff) <= atol:
        reason = f"agrees within {atol:g} percentage point{'s' if atol != 1 else ''}"
    elif atol is None and abs(diff) <= AGREE_RTOL * abs(paper):
        reason = f"agrees within {AGREE_RTOL:.0%}"
    return {"quantity": quantity, "ours": ours, "paper": float(paper), "difference": diff, "reason": reason}


def _conditions_note(ctx):
    T = sorted({c.temperature_C for c in ctx.study.conditions})
    f = sorted({c.frequency_Hz for c in ctx.study.conditions})
    return (f"{len(ctx.study.conditions)} conditions (T {'/'.join(f'{t:g}' for t in T)} degC x "
            f"f {'/'.join(f'{x:g}' for x in f)} Hz) at A = {ctx.study.conditions[0].amplitude_m:g} m")


def _stop_contacts(conditions, role, params):
    """Conditions in which a verified design rides a stop, as text (empty when none)."""
    c = conditions[(conditions["role"] == role) & (conditions["stop_penetration"].fillna(0.0) > 0)]
    parts = []
    for _, r in c.iterrows():
        stop = "jounce" if r["travel_max"] > params.L_JA else "rebound"
        parts.append(f"{r['temperature_C']:g} degC/{r['frequency_Hz']:g} Hz ({stop}, "
                     f"{r['stop_penetration'] * 1e3:.0f} mm)")
    return ", ".join(parts)


def comparison_table(inputs, runs, cfg, ctx):
    """One row per number the paper reports: quantity, ours, paper, difference, reason."""
    params = ctx.params
    amp = cfg.study.amplitude_m
    ver, opt_json = inputs["verification"], inputs["optimum"]
    conds = inputs["verification_conditions"]
    base, opt, pap = (_role(ver, r) for r in ("baseline", "optimum", "paper_optimum"))
    opt_missing = None if opt["status"] == "ok" else f"our optimum failed on the full model: {opt['message']}"
    base_missing = None if base["status"] == "ok" else f"the baseline failed on the full model: {base['message']}"
    rows = []

    # Fig. 12: baseline RMS and peak at 3 Hz.
    s20, s120 = runs["study"][20.0], runs["study"][120.0]
    if abs(amp - PAPER_AMPLITUDE_FIG12) > 1e-12:
        amp_reason = (f"the amplitude: the paper's 36.98 needs {PAPER_AMPLITUDE_FIG12:g} m, this run uses {amp:g} m "
                      "(MODEL.md section 7)")
        peak_reason = (f"the amplitude: the paper's Fig. 12 values need {PAPER_AMPLITUDE_FIG12:g} m, this run uses "
                       f"{amp:g} m (MODEL.md section 7)")
    else:
        amp_reason = (f"at {amp:g} m the baseline {rf.stop_note(s20, params)} (a period-{s20['orbit_periods']} "
                      "orbit); the paper's model has no travel stops (MODEL.md sections 6-7)")
        peak_reason = amp_reason
    rows.append(_row("baseline RMS acceleration, 20 degC, 3 Hz [m/s^2] (Fig. 12)", s20["rms_acceleration"],
                     rf.PAPER_RMS_3HZ[20.0], amp_reason))
    with np.errstate(divide="ignore", invalid="ignore"):
        rise = (np.float64(s120["rms_acceleration"]) / np.float64(s20["rms_acceleration"]) - 1) * 100
    rows.append(_row("baseline RMS acceleration, 120 degC, 3 Hz [m/s^2] (Fig. 12)", s120["rms_acceleration"],
                     rf.PAPER_RMS_3HZ[120.0],
                     f"{amp_reason}; the paper's RMS rises 5.1 % from 20 to 120 degC, ours changes "
                     f"{rise:+.2f} % (charge rule '{params.charge}', MODEL.md section 8)"))
    rows.append(_row("baseline peak acceleration, 20 degC, 3 Hz [m/s^2] (Fig. 12, 'about 76')",
                     s20["peak_acceleration"], rf.PAPER_PEAK_ACC, peak_reason))

    # Fig. 11: peak side force along the sinusoid.
    sweep = [runs["sweep"][T] for T in rf.FIG_TEMPERATURES_C]
    peak = max((r["max_side_force"] for r in sweep if _finite(r["max_side_force"])), default=np.nan)
    A_s, f_s = runs["sweep_amplitude"], runs["sweep_frequency"]
    rows.append(_row(f"baseline peak side force, {A_s:g} m, {f_s:g} Hz [kN] (Fig. 11, 'approaching 40')",
                     peak * rf.KN, rf.PAPER_PEAK_SIDE_FORCE * rf.KN,
                     "the paper gives only 'approaching 40 kN' read off its Fig. 11; ours is the peak over the "
                     f"steady-state window, where the baseline {rf.stop_note(sweep[0], params)} (the paper has no "
                     "stops)"))

    # Baseline L2.
    L2 = float(crank_length_of(BASELINE_DESIGN, params)[0])
    overrides = ", ".join(sorted(cfg.model.parameters)) or "none"
    rows.append(_row("baseline crank length L2 [m] (equilibrium formula)", L2, PAPER_BASELINE_L2,
                     f"the equilibrium formula of MODEL.md section 2 on this run's parameters (overrides of "
                     f"Table A1: {overrides})"))

    # Table 1: the optimum design.
    for j, k in enumerate(DESIGN_VARIABLES):
        lo, hi = ctx.lower[j], ctx.upper[j]
        paper, ours = float(PAPER_OPTIMUM_DESIGN[k]), float(opt_json["design"][k])
        reason = "our optimum is found on our bounds and our model; the paper's search space is not given"
        if not lo <= paper <= hi:
            reason += f" (the paper's value lies outside our bounds {lo:g}-{hi:g})"
        row = _row(f"optimum {k} [{'-' if k == 'n' else 'm'}] (Table 1)", ours, paper, reason)
        if row["reason"].startswith("agrees"):
            row["reason"] += ", found independently on our bounds and our model"
        for b, side in ((lo, "lower"), (hi, "upper")):
            if k != "n" and abs(ours - b) <= BOUND_RTOL * (hi - lo):
                row["reason"] += f"; ours sits on the {side} bound {b:g} of our design space"
        rows.append(row)

    # Table 2: objectives at the optimum.
    pap_f1, pap_f2 = pap["f1"], pap["f2"]
    t2_reason = (f"a different optimum design, on our model over {_conditions_note(ctx)}; the paper's optimum on "
                 f"our model gives f1 {fmt(pap_f1)} m/s^2, f2 {fmt(pap_f2)} N")
    rows.append(_row("optimum f1, metamodel predicted [m/s^2] (Table 2)", opt_json["f1_pred"],
                     PAPER_TABLE2["f1_pred"], t2_reason))
    rows.append(_row("optimum f1, verified on the full model [m/s^2] (Table 2)", opt["f1"], PAPER_TABLE2["f1"],
                     t2_reason, missing=opt_missing))
    rows.append(_row("optimum f2 = max |F_cs|, metamodel predicted [N] (Table 2)", opt_json["f2_pred"],
                     PAPER_TABLE2["f2_pred"], t2_reason))
    rows.append(_row("optimum f2 = max |F_cs|, verified on the full model [N] (Table 2)", opt["f2"],
                     PAPER_TABLE2["f2"], t2_reason, missing=opt_missing))
    for r in ("f1", "f2"):
        paper_err = (PAPER_TABLE2[f"{r}_pred"] - PAPER_TABLE2[r]) / PAPER_TABLE2[r] * 100
        rows.append(_row(f"optimum {r}: relative error of the metamodel [%] (Table 2, 'below 2.24 %')",
                         100 * opt[f"rel_error_{r}"], paper_err,
                         f"our metamodel at our optimum ({selected_note(inputs['validation'], r)})",
                         atol=AGREE_ATOL_PP, missing=opt_missing))

    # Fig. 15: improvements (change, negative = reduction, as the paper writes it).
    implied = {r: PAPER_TABLE2[r] / (1 + rf.PAPER_IMPROVEMENT[r] / 100) for r in ("f1", "f2")}
    for r, unit in (("f1", "m/s^2"), ("f2", "N")):
        rows.append(_row(f"change of {r}, optimum vs baseline, full model [%] (Fig. 15)",
                         -opt[f"improvement_{r}_percent"], rf.PAPER_IMPROVEMENT[r],
                         f"relative to our baseline ({r} {fmt(base[r])} {unit} at {amp:g} m); the paper's Table 2 and "
                         f"Fig. 15 imply a baseline {r} of {fmt(implied[r])} {unit}", atol=AGREE_ATOL_PP,
                         missing=opt_missing or base_missing))
    for r, unit in (("f1", "m/s^2"), ("f2", "N")):
        rows.append(_row(f"baseline {r} on the full model [{unit}] (implied by Table 2 and Fig. 15)", base[r],
                         implied[r], f"this run's {_conditions_note(ctx)}; the implied baseline side force "
                         f"{fmt(implied['f2'] * rf.KN)} kN matches Fig. 11's 0.2 m, not 0.05 m"
                         if r == "f2" else f"this run's {_conditions_note(ctx)}; {amp_reason}", missing=base_missing))

    # The paper's optimum on our model against its Table 2.
    contact = _stop_contacts(conds, "paper_optimum", params)
    pap_reason = f"on our model over {_conditions_note(ctx)}"
    if contact:
        pap_reason += f"; started from rest it rides a travel stop at {contact} (MODEL.md section 7)"
    pap_missing = None if pap["status"] == "ok" else f"the paper's optimum failed on our full model: {pap['message']}"
    rows.append(_row("the paper's optimum on our full model: f1 [m/s^2] (Table 2 verified)", pap_f1,
                     PAPER_TABLE2["f1"], pap_reason, missing=pap_missing))
    rows.append(_row("the paper's optimum on our full model: f2 [N] (Table 2 verified)", pap_f2,
                     PAPER_TABLE2["f2"], pap_reason, missing=pap_missing))

    # Fig. 14: metamodel accuracy.
    val = inputs["validation"]
    for r in ("f1", "f2"):
        v = _selected_test_row(val, r)
        note = selected_note(val, r)
        rows.append(_row(f"metamodel R^2 of {r}, test (Fig. 14)", v["r2"] if v is not None else np.nan,
                         rf.PAPER_R2[r], f"{note}; the paper: RBF on its {PAPER_DOE_SIZE}-point DOE of its model"))
        rows.append(_row(f"metamodel test RMSE of {r} [{'m/s^2' if r == 'f1' else 'N'}] (Section 4.3)",
                         v["rmse"] if v is not None else np.nan, PAPER_TEST_RMSE[r],
                         f"{note}; the objectives' scale differs (see the baseline rows)"))

    # Fig. 13: Sobol shares.
    sob = inputs["sobol"]
    bounds = ", ".join(f"{k} {ctx.lower[j]:g}-{ctx.upper[j]:g}" for j, k in enumerate(DESIGN_VARIABLES))
    for r in ("f1", "f2"):
        for k in DESIGN_VARIABLES:
            s = sob[(sob["response"] == r) & (sob["variable"] == k)]
            ours = float(s["share_percent"].iloc[0]) if len(s) else np.nan
            reason = (f"indices of our metamodel on our bounds ({bounds}), share = S_Ti / sum_j S_Tj; the paper "
                      "gives neither its bounds nor how it turns indices into shares")
            if len(s) and not bool(s["distinguishable"].iloc[0]):
                reason += "; our index is not distinguishable from zero"
            rows.append(_row(f"Sobol share of {k} for {r} [%] (Fig. 13)", ours, rf.PAPER_SHARES[r][k], reason,
                             atol=AGREE_ATOL_PP))
    return pd.DataFrame(rows, columns=["quantity", "ours", "paper", "difference", "reason"])


def _selected_test_row(validation, response):
    v = validation[(validation["response"] == response) & validation["selected"].astype(bool)
                   & (validation["split"] == "test")]
    return v.iloc[0] if len(v) else None


def selected_note(validation, response):
    v = _selected_test_row(validation, response)
    if v is None:
        return "no selected metamodel"
    return f"our {v['model']} fitted to {int(v['n_train'])} designs, tested on {int(v['n_eval'])}"


def _comparison_formats():
    def cell(v):
        return fmt(v, sig=5)
    return {"ours": cell, "paper": cell, "difference": cell}


def _comparison_display(comp):
    """The comparison with a relative difference (blank for quantities that are percentages)."""
    d = comp.copy()
    in_percent = d["quantity"].str.contains("[%]", regex=False)
    rel = np.where((d["paper"] != 0) & ~in_percent, d["difference"] / d["paper"].abs() * 100, np.nan)
    d.insert(4, "difference [%]", rel)
    return d


# ---------------------------------------------------------------------------
# The stage.

def report(inputs: dict, manifest: dict, cfg, ctx) -> ReportOutput:
    """Figures, tables and the Markdown / HTML report of a finished run.

    Parameters
    ----------
    inputs : dict
        The run's artifacts: DataFrames ``samples``, ``simulations``,
        ``responses``, ``validation``, ``predictions``, ``sobol``, ``pareto``,
        ``verification``, ``verification_conditions`` and the dict ``optimum``.
    manifest : dict
        The run's manifest (``timings`` per stage [s], ``versions``, ...).
    cfg : Config
        The effective configuration (the report uses its ``report`` section,
        the study amplitude and the whole config for the record).
    ctx : ModelContext

    Returns
    -------
    ReportOutput
    """
    params = ctx.params
    runs = rf.model_runs(cfg, ctx)
    figures = {
        "fig07_gas_pressure.png": rf.fig07_gas_pressure(runs, params),
        "fig08_wheel_force.png": rf.fig08_wheel_force(runs, params),
        "fig10_damping_force.png": rf.fig10_damping_force(runs, params),
        "fig11_side_force.png": rf.fig11_side_force(runs, params),
        "fig12_acceleration.png": rf.fig12_acceleration(runs),
        "fig13_sobol.png": rf.fig13_sobol(inputs["sobol"]),
        "fig14_metamodel.png": rf.fig14_metamodel(inputs["validation"], inputs["predictions"]),
        "fig15_improvement.png": rf.fig15_improvement(inputs["verification"]),
        "pareto_front.png": rf.pareto_front(inputs["pareto"], inputs["verification"], inputs["optimum"]),
        "pareto_designs.png": rf.pareto_designs(inputs["pareto"], inputs["optimum"], ctx.lower, ctx.upper,
                                              (ctx.study.L2_min, ctx.study.L2_max)),
    }
    comparison = comparison_table(inputs, runs, cfg, ctx)
    title, blocks, tables = _document(inputs, manifest, cfg, ctx, comparison)
    images = {name: figure_png(fig, cfg.report.figure_dpi) for name, fig in figures.items()}
    documents = {"report.md": render_markdown(title, blocks), "report.html": render_html(title, blocks, images)}
    tables = {"comparison.csv": comparison, **tables}
    return ReportOutput(figures=images, documents=documents, tables=tables)


def _document(inputs, manifest, cfg, ctx, comparison):
    """Title, the list of blocks (text, tables, figures) and the extra CSV tables."""
    samples, responses, sims = inputs["samples"], inputs["responses"], inputs["simulations"]
    validation, sobol, ver, optimum = inputs["validation"], inputs["sobol"], inputs["verification"], inputs["optimum"]
    opt, base = _role(ver, "optimum"), _role(ver, "baseline")
    title = f"ISU robust design study: run '{cfg.run.name}'"
    cap = {name: FigureBlock(name, text) for name, text in FIGURE_CAPTIONS.items()}
    n_failed = int((responses["status"] != "ok").sum())
    n_feasible = int(responses["feasible"].astype(bool).sum())
    B = []
    B.append(("cite", f"Reproduces {CITATION}"))
    B.append(("p", "A model of a hydropneumatic in-arm suspension unit (Beattie-Bridgeman nitrogen spring, "
                   "orifice damper, crank-slider linkage, 1-DOF ride model with travel stops) and a surrogate "
                   "design-of-experiments pipeline: Latin hypercube, full-model simulations, metamodels, Sobol "
                   "indices, NSGA-II with a local polish, verification on the full model. The model is the one "
                   "of MODEL.md; where its numbers differ from the paper's, the comparison table below says by "
                   "how much and why."))
    B.append(("h2", "At a glance"))
    B.append(("ul", [
        f"{len(samples)} sampled designs, {n_failed} failed on the full model, {n_feasible} feasible "
        f"({_conditions_note(ctx)}).",
        f"Chosen optimum ({optimum.get('selection')}): f1 {fmt(opt['f1'])} m/s^2 and f2 {fmt(opt['f2'])} N on the "
        f"full model (predicted {fmt(optimum['f1_pred'])} / {fmt(optimum['f2_pred'])}), "
        f"{'feasible' if bool(opt['feasible']) else 'NOT feasible'} on the full model.",
        f"Against the baseline (f1 {fmt(base['f1'])}, f2 {fmt(base['f2'])} N): f1 "
        f"{_pct(-opt['improvement_f1_percent'])}, f2 {_pct(-opt['improvement_f2_percent'])} "
        "(paper: -53.3 % and -81.4 %).",
        *([] if optimum.get("feasible_found", True) else
          ["The optimiser found no feasible design on the metamodels: the optimum is the least infeasible "
           "point of the front."]),
    ]))

    B.append(("h2", "Run"))
    B.append(("p", f"Run name '{cfg.run.name}', data folder {cfg.run.data_dir}/{cfg.run.name}, config digest "
                   f"{manifest.get('config_digest', cfg.digest())}. Wall time per stage (from the manifest; the "
                   "report stage records its own time after it has written this page):"))
    B.append(Table(timings_table(manifest), "Timings", {"wall time [s]": lambda v: f"{v:.2f}"}))
    versions = manifest.get("versions", {})
    if versions:
        B.append(("p", "Versions: " + ", ".join(f"{k} {v}" for k, v in versions.items()) + "."))
    B.append(("p", "The effective configuration (every setting, defaults included):"))
    B.append(("pre", yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False, default_flow_style=None)))

    B.append(("h2", "The model of the baseline design (paper Figs. 7-12)"))
    B.append(("p", f"Equation of state '{ctx.eos}', charge rule '{ctx.params.charge}', check valve open in "
                   f"{ctx.params.check_valve}. Figs. 10-11 follow the sinusoid {cfg.report.trajectory_amplitude_m:g} "
                   f"m, {cfg.report.trajectory_frequency_Hz:g} Hz (the paper's), Fig. 12 the study amplitude "
                   f"{cfg.study.amplitude_m:g} m at 3 Hz."))
    for name in ("fig07_gas_pressure.png", "fig08_wheel_force.png", "fig10_damping_force.png",
                 "fig11_side_force.png", "fig12_acceleration.png"):
        B.append(cap[name])

    B.append(("h2", "Sample and full-model simulations"))
    by_reason, by_cond = failure_tables(responses, sims)
    B.append(("p", f"{len(samples)} designs x {len(ctx.study.conditions)} conditions = {len(sims)} simulations; "
                   f"{n_failed} designs failed (a design fails when any of its conditions fails), "
                   f"{int((sims['status'] != 'ok').sum())} simulations failed; {n_feasible} designs are feasible "
                   f"(every RMS <= {cfg.study.rms_limit_m_s2:g} m/s^2 and {cfg.study.L2_min_m:g} <= L2 <= "
                   f"{cfg.study.L2_max_m:g} m)."))
    if len(by_reason):
        B.append(Table(by_reason, "Failed simulations by reason"))
    else:
        B.append(("p", "No simulation failed."))
    B.append(Table(by_cond, "Simulations per condition"))

    B.append(("h2", "Metamodels (paper Fig. 14)"))
    vt = validation[["response", "model", "split", "r2", "rmse", "fit_time_s", "n_train", "n_eval", "selected"]]
    B.append(Table(vt, "Validation of the metamodel candidates (test: held-out designs; cv: cross-validation)",
                   {"r2": lambda v: fmt(v, 5), "fit_time_s": lambda v: fmt(v, 3)}))
    B.append(cap["fig14_metamodel.png"])

    B.append(("h2", "Sensitivity (paper Fig. 13)"))
    st = sobol[["response", "variable", "first_order", "first_low", "first_high", "total", "total_low",
                "total_high", "share_percent", "distinguishable"]]
    B.append(Table(st, f"Sobol indices on the selected metamodels ({cfg.sensitivity.confidence:.0%} bootstrap "
                       "confidence intervals)", {c: lambda v: fmt(v, 3) for c in st.columns[2:9]}))
    B.append(cap["fig13_sobol.png"])

    B.append(("h2", "Optimum (paper Table 1)"))
    t1 = optimum_table(optimum, ctx.params)
    B.append(Table(t1, "Design variables: baseline, our optimum, the paper's optimum",
                   {"change [%]": _pct, "paper's change [%]": _pct}))
    pol = optimum.get("polish") or {}
    n_front = optimum.get("n_front", len(inputs["pareto"]))
    B.append(("p", f"Selection '{optimum.get('selection')}' from a front of {n_front} "
                   f"points; local polish '{pol.get('method', '?')}' "
                   f"({'improved the point' if pol.get('improved') else 'kept the NSGA-II point'}); "
                   f"feasible point found on the metamodels: {'yes' if optimum.get('feasible_found') else 'no'}."))
    B.append(cap["pareto_front.png"])
    B.append(cap["pareto_designs.png"])

    B.append(("h2", "Verification on the full model (paper Table 2, Fig. 15)"))
    t2 = verification_table(ver)
    B.append(Table(t2, "Objectives at the optimum: metamodel and full model",
                   {"relative error [%]": lambda v: _pct(v, 2), "metamodel predicted": lambda v: fmt(v, 6),
                    "verification (full model)": lambda v: fmt(v, 6), "paper predicted": lambda v: fmt(v, 6),
                    "paper verified": lambda v: fmt(v, 6)}))
    rt = roles_table(ver)
    B.append(Table(rt, "The optimum, the baseline and the paper's optimum on our full model (change: vs the "
                       "baseline, negative is better)", {"f1 change [%]": _pct, "f2 change [%]": _pct}))
    front = ver[ver["role"] == "pareto"]
    if len(front):
        B.append(("p", f"{len(front)} Pareto points verified: median |relative error| of f1 "
                       f"{fmt(100 * front['rel_error_f1'].abs().median(), 3)} %, of f2 "
                       f"{fmt(100 * front['rel_error_f2'].abs().median(), 3)} %; "
                       f"{int(front['feasible'].astype(bool).sum())} of them feasible on the full model."))
    B.append(cap["fig15_improvement.png"])

    B.append(("h2", "Comparison with the paper"))
    B.append(("p", "Every number the paper reports (MODEL.md section 8) against this run. Difference = ours - "
                   "paper. Changes are (optimum - baseline) / baseline, so a reduction is negative as in the paper. "
                   "The paper's numbers are for comparison, not for tuning: it leaves settings out (bounds, RMS "
                   "window, amplitude of Fig. 12) and some of its numbers contradict each other."))
    B.append(Table(_comparison_display(comparison), "Ours vs the paper",
                   {**_comparison_formats(), "difference [%]": _pct}))
    extra = {"optimum_table.csv": t1, "verification_table.csv": t2, "timings.csv": timings_table(manifest)}
    return title, B, extra
