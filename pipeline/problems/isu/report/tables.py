"""Tables of the report, read from the run's artifacts (nothing is computed anew)."""
from __future__ import annotations

import numpy as np
import pandas as pd

from .. import paper
from ....model.parameters import BASELINE_DESIGN, DESIGN_VARIABLES
from ....model.ride import STATUS_MESSAGES
from ....model.study import OBJECTIVES, crank_length_of

ROLES = ("optimum", "baseline", "paper_optimum")  # the verified designs other than the front
VARIABLE_UNITS = {"L1": "m", "L3": "m", "Dz": "m", "Dd": "m", "n": "-", "L2": "m"}
# Failures that are not a kernel status (rejected before the integration), by reason.
REASON_TEXT = {"invalid_design": "the linkage cannot represent the design (rejected before the integration)"}


def objective(name):
    """The study's objective ``name`` ("f1", "f2"): ``.name``, ``.unit``, ``.label``, ``.tex``."""
    return next(o for o in OBJECTIVES if o.name == name)


def role(verification, name):
    """The verification row of a role ("optimum", "baseline", "paper_optimum"), or None."""
    r = verification[verification["role"] == name]
    return r.iloc[0] if len(r) else None


def reason_text(code, reason):
    """A sentence for a failure cause: the model's status message, else :data:`REASON_TEXT`."""
    return STATUS_MESSAGES.get(int(code)) or REASON_TEXT.get(reason, reason)


def failures_by_cause(simulations):
    """Failed simulations grouped by their status code: one row per cause.

    Parameters
    ----------
    simulations : DataFrame
        ``simulations.parquet``: ``sample_id``, ``status_code`` (0 = ok) and
        ``reason`` (the code's name in lower case).

    Returns
    -------
    DataFrame
        ``cause``, ``what happened``, ``failed simulations``, ``designs``,
        most frequent cause first.
    """
    bad = simulations[simulations["status_code"] != 0]
    by = (bad.groupby(["status_code", "reason"]).agg(n=("sample_id", "size"), designs=("sample_id", "nunique"))
          .reset_index().sort_values(["n", "status_code"], ascending=[False, True]))
    return pd.DataFrame({"cause": by["reason"].astype(str),
                         "what happened": [reason_text(c, r) for c, r in zip(by["status_code"], by["reason"])],
                         "failed simulations": by["n"].astype(np.int64),
                         "designs": by["designs"].astype(np.int64)}).reset_index(drop=True)


def conditions_table(simulations):
    """Simulations (design x condition), failures, designs with several steady states, stop contacts of the
    worst orbit and its RMS per condition (``simulations.parquet`` has a row per orbit, ``orbit_id`` 0 the
    worst, -1 a failed condition)."""
    worst = simulations[simulations["orbit_id"] <= 0]
    several = simulations[simulations["orbit_id"] == 1].groupby(["temperature_C", "frequency_Hz", "amplitude_m"])
    cond = (worst.assign(failed=worst["status"] != "ok", stop=worst["stop_penetration"].fillna(0.0) > 0)
            .groupby(["temperature_C", "frequency_Hz", "amplitude_m"])
            .agg(simulations=("failed", "size"), failed=("failed", "sum"), on_a_stop=("stop", "sum"),
                 rms_median=("rms_acceleration", "median"), rms_max=("rms_acceleration", "max")))
    cond.insert(2, "several", several.size().reindex(cond.index, fill_value=0).astype(np.int64))
    cond = cond.reset_index()
    cond.columns = ["T [degC]", "f [Hz]", "A [m]", "simulations", "failed", "several orbits",
                    "worst orbit rides a stop", "median worst RMS [m/s^2]", "max RMS [m/s^2]"]
    return cond


def optimum_table(optimum, params):
    """Table 1 of the paper: variable, initial (baseline), optimal, change in %, paper's optimum."""
    rows = []
    base_L2 = float(crank_length_of(BASELINE_DESIGN, params)[0])
    paper_L2 = float(crank_length_of(paper.OPTIMUM_DESIGN, params)[0])
    for k in (*DESIGN_VARIABLES, "L2"):
        init = base_L2 if k == "L2" else BASELINE_DESIGN[k]
        opt = optimum["L2"] if k == "L2" else optimum["design"][k]
        opt = np.nan if opt is None else opt
        theirs = paper_L2 if k == "L2" else paper.OPTIMUM_DESIGN[k]
        rows.append({"variable": f"{k} [{VARIABLE_UNITS[k]}]", "initial (baseline)": init,
                     "optimal (ours)": opt, "change [%]": (opt - init) / init * 100.0,
                     f"paper's optimum ({paper.OPTIMUM_SOURCE})": theirs,
                     "paper's change [%]": (theirs - init) / init * 100.0})
    return pd.DataFrame(rows, dtype=object)  # object: n stays an integer


def verification_table(verification):
    """Table 2 of the paper: per objective, the recommendation on the full model, and the metamodels' last
    proposal (predicted before it was simulated) against the full model, with its relative error."""
    opt = role(verification, "optimum")
    prop = role(verification, "proposal") if (verification["role"] == "proposal").any() else opt
    items = [(o.name, f"{o.label} [{o.unit}]") for o in OBJECTIVES]
    items.append(("max_rms", "max RMS over the conditions [m/s^2]"))
    rows = []
    for r, label in items:
        t2_pred, t2 = paper.TABLE2.get(f"{r}_pred"), paper.TABLE2.get(r)
        rows.append({"objective": label, "recommendation (full model)": opt[r],
                     "metamodel predicted": prop[f"{r}_pred"], "verification (full model)": prop[r],
                     "relative error [%]": 100.0 * prop[f"rel_error_{r}"] if f"rel_error_{r}" in prop else np.nan,
                     "paper predicted": t2_pred.value if t2_pred else np.nan,
                     "paper verified": t2.value if t2 else np.nan})
    return pd.DataFrame(rows)


def roles_table(verification):
    """The verified designs other than the front: optimum, baseline, the paper's optimum."""
    rows = []
    for name in ROLES:
        r = role(verification, name)
        if r is None:
            continue
        rows.append({"design": name.replace("_", " "), "L2 [m]": r["L2"], "f1 [m/s^2]": r["f1"], "f2 [N]": r["f2"],
                     "max RMS [m/s^2]": r["max_rms"], "feasible": bool(r["feasible"]),
                     "f1 change [%]": -r["improvement_f1_percent"], "f2 change [%]": -r["improvement_f2_percent"],
                     "status": r["status"] if r["status"] == "ok" else f"{r['status']}: {r['message']}"})
    return pd.DataFrame(rows)


def selected_test_row(validation, response):
    """The test-split row of the selected metamodel of ``response``, or None."""
    v = validation[(validation["response"] == response) & validation["selected"].astype(bool)
                   & (validation["split"] == "test")]
    return v.iloc[0] if len(v) else None


def selected_note(validation, response):
    """'our rbf fitted to 32 designs, tested on 8'."""
    v = selected_test_row(validation, response)
    if v is None:
        return "no selected metamodel"
    return f"our {v['model']} fitted to {int(v['n_train'])} designs, tested on {int(v['n_eval'])}"


def conditions_note(conditions):
    """'9 conditions (T 20/70/120 degC x f 1/2/3 Hz) at A = 0.05 m'."""
    T = sorted({c.temperature_C for c in conditions})
    f = sorted({c.frequency_Hz for c in conditions})
    return (f"{len(conditions)} conditions (T {'/'.join(f'{t:g}' for t in T)} degC x "
            f"f {'/'.join(f'{x:g}' for x in f)} Hz) at A = {conditions[0].amplitude_m:g} m")


def stop_contacts(conditions, name, params):
    """Conditions in which a verified design, started from rest, rides a stop, as text (empty when none)."""
    c = conditions[(conditions["role"] == name) & conditions["from_rest"].astype(bool)
                   & (conditions["stop_penetration"].fillna(0.0) > 0)]
    parts = []
    for _, r in c.iterrows():
        stop = "jounce" if r["travel_max"] > params.L_JA else "rebound"
        parts.append(f"{r['temperature_C']:g} degC/{r['frequency_Hz']:g} Hz ({stop}, "
                     f"{r['stop_penetration'] * 1e3:.0f} mm)")
    return ", ".join(parts)


def readings_table(verification):
    """Both readings of the objectives (MODEL.md section 7) for the baseline, the paper's optimum and ours.

    Parameters
    ----------
    verification : DataFrame
        ``verification.csv``: per design ``f1_from_rest``, ``f2_from_rest`` (the orbit the start from
        rest reaches, the paper's reading), ``f1_worst``, ``f2_worst`` (every steady state found) and
        ``worst_differs``.
    """
    rows = []
    for name in ("baseline", "paper_optimum", "optimum"):
        r = role(verification, name)
        if r is None:
            continue
        rows.append({"design": name.replace("_", " "), "f1 from rest [m/s^2]": r["f1_from_rest"],
                     "f1 worst [m/s^2]": r["f1_worst"], "f2 from rest [N]": r["f2_from_rest"],
                     "f2 worst [N]": r["f2_worst"], "worst differs from rest": bool(r["worst_differs"])})
    return pd.DataFrame(rows)


def hidden_orbits(conditions, name, params):
    """One sentence per condition where the worst steady state of a verified design is not the one
    the start from rest reaches (empty list when there is none).

    Parameters
    ----------
    conditions : DataFrame
        ``verification_conditions.csv``: one row per design, condition and orbit (``orbit_id`` 0 = the
        largest RMS), with ``basin_share`` and ``from_rest``.
    name : str
        The role ("optimum", "baseline", "paper_optimum").
    params : ISUParameters
        For the stops' names.
    """
    out = []
    c = conditions[conditions["role"] == name]
    for (T, f), rows in c.groupby(["temperature_C", "frequency_Hz"], sort=False):
        ok = rows[rows["status"] == "ok"].sort_values("orbit_id")
        rest = ok[ok["from_rest"].astype(bool)]
        if not len(ok) or (len(rest) and int(rest["orbit_id"].iloc[0]) == 0):
            continue
        worst = ok.iloc[0]
        start = (f"the start from rest reaches an orbit of RMS {rest['rms_acceleration'].iloc[0]:.3g} m/s^2"
                 if len(rest) else "the start from rest fails")
        out.append(f"At {T:g} degC, {f:g} Hz {start}, but {worst['basin_share']:.0%} of the starts reach "
                   f"{_orbit_words(worst, params)} of RMS {worst['rms_acceleration']:.3g} m/s^2.")
    return out


def _orbit_words(orbit, params):
    """'a non-periodic motion' / 'an orbit riding the rebound stop by 11 mm' / 'an orbit'."""
    what = "an orbit" if orbit["orbit_periods"] else "a non-periodic motion"
    if not orbit["stop_penetration"] > 0:
        return what
    stops = [s for s, hit in (("jounce", orbit["travel_max"] > params.L_JA),
                              ("rebound", orbit["travel_min"] < params.L_RE)) if hit]
    return f"{what} riding the {' and '.join(stops)} stop by {orbit['stop_penetration'] * 1e3:.0f} mm"


def refine_table(history):
    """The refine stage's rounds: designs added, errors at the chosen point, hypervolume, time."""
    cols = {"round": "round", "designs_added": "designs added", "added": "added (reason: sample ids)",
            "designs_simulated": "designs simulated so far"}
    out = history[list(cols)].rename(columns=cols)
    for o in OBJECTIVES:
        out[f"{o.name} predicted"] = history[f"{o.name}_pred"]
        out[f"{o.name} full model"] = history[f"{o.name}_full"]
        out[f"{o.name} error [%]"] = 100.0 * history[f"rel_error_{o.name}"]
    out["refuted"] = history["refuted"].map({True: "yes", False: ""})
    out["hypervolume"] = history["hypervolume"]
    out["its change [%]"] = 100.0 * history["hv_rel_change"]
    out["status"] = history["status"]
    out["time [s]"] = history["time_s"]
    return out
