"""The ISU's model commands: ``isu evaluate | curves | damper | ride-limit`` for one design.

``isu evaluate --json`` is a contract (an independent implementation of
MODEL.md is checked against it): the reading (``orbit``: ``worst`` or
``from_rest``), per condition its figures (in the worst reading the envelope
over its orbits, and the spread of the RMS of the entry it is read from:
:data:`SPREAD_KEYS`), the ``orbits`` list (:data:`ORBIT_KEYS`, largest RMS first),
``n_orbits``, ``n_starts``, ``n_failed_starts``; the objectives, ``feasible``
and the ``violations`` that make a design infeasible
(:meth:`~pipeline.model.study.StudyResult.violations`).
"""
from __future__ import annotations

import json

from ...cli_values import _choice, _fmt, parse_list
from ...config import load_config, parse_config
from ...jsonable import jsonable
from ...model.parameters import CHARGE_CHOICES, EOS_CHOICES, temperature_problem
from ...model.study import ORBIT_CHOICES
from .design_input import parse_design


def _model_inputs(args):
    """What every model command starts from: the design, the config, the parameters and the equation of state.

    Returns
    -------
    (design dict, Config, ISUParameters, eos name)
        The config is ``--config`` or the built-in paper study; ``--charge``
        and ``--eos`` (where the command has them) override the config's.
    """
    design = parse_design(args.design)
    cfg = load_config(args.config) if args.config else parse_config({}, default_name="default")
    params = cfg.model.isu_parameters()
    if getattr(args, "charge", None):
        params = params.replace(charge=_choice("charge", args.charge, CHARGE_CHOICES))
    eos = _choice("eos", args.eos, EOS_CHOICES) if getattr(args, "eos", None) else cfg.model.eos
    return design, cfg, params, eos


# -- commands ----------------------------------------------------------------

#: Figures of each orbit in the ``orbits`` list of ``isu evaluate --json`` (the contract MODEL.md is checked by).
ORBIT_KEYS = ("rms_acceleration", "peak_acceleration", "max_side_force", "travel_min", "travel_max",
              "stop_penetration", "stop_force_peak", "orbit_periods", "basin_share", "from_rest", "rms_spread",
              "n_windows")
#: What each condition says of the entry its RMS is read from (the worst orbit; from rest, the rest start's):
#: the spread of the RMS over the windows read [m/s^2] and their number (a periodic orbit: 0.0 and 1).
SPREAD_KEYS = ("rms_spread", "n_windows")
#: Figures of each condition (in the worst reading the envelope over its orbits).
CONDITION_KEYS = ("rms_acceleration", "peak_acceleration", "max_side_force", "travel_min", "travel_max",
                  "stop_penetration", "stop_force_peak", "orbit_periods", "settle_time")


def _orbits_of(res, i, j):
    """Orbits of design i at condition j (largest RMS first, dicts of :data:`ORBIT_KEYS`) and the counts
    ``n_orbits``, ``n_starts``, ``n_failed_starts``."""
    idx = res.orbits.of(i, j)
    orbits = [{key: getattr(res.orbits, key)[o] for key in ORBIT_KEYS} for o in idx]
    counts = {name: int(getattr(res, name)[i, j]) for name in ("n_orbits", "n_starts", "n_failed_starts")}
    return orbits, counts


def _condition_docs(res, settings, i=0):
    """Per condition of design i: the condition, status, figures (in the worst reading the envelope over
    its orbits), ``rms_spread`` and ``n_windows`` of the entry its RMS is read from (:data:`SPREAD_KEYS`),
    ``orbits``, ``n_orbits``, ``n_starts``, ``n_failed_starts``."""
    r, nc = res.rides, len(settings.conditions)
    read = res.reading_orbits()[i]
    conds = []
    for j, c in enumerate(settings.conditions):
        k = i * nc + j
        orbits, counts = _orbits_of(res, i, j)
        spread = ({key: getattr(res.orbits, key)[read[j]] for key in SPREAD_KEYS} if read[j] >= 0
                  else {"rms_spread": None, "n_windows": 0})
        conds.append({"temperature_C": c.temperature_C, "frequency_Hz": c.frequency_Hz,
                      "amplitude_m": c.amplitude_m, "status": str(r.status[k]), "message": str(r.message[k]),
                      **{key: getattr(r, key)[k] for key in CONDITION_KEYS}, **spread, "orbits": orbits,
                      **counts})
    return conds


def cmd_evaluate(args):
    from . import cli_terrain
    from ...model.study import OBJECTIVES, evaluate_designs

    design, cfg, params, eos = _model_inputs(args)
    if cli_terrain.wants_terrain(args, cfg):
        return cli_terrain.cmd_evaluate_terrain(args, design, cfg, params, eos)
    st = cfg.study
    temps = parse_list("temperature", args.temperature, check=temperature_problem) if args.temperature is not None else None
    freqs = parse_list("frequency", args.frequency, positive=True) if args.frequency is not None else None
    amp = parse_list("amplitude", args.amplitude, positive=True)[0] if args.amplitude is not None else None
    full_study = args.temperature is None and args.frequency is None
    reading = _choice("orbit", args.orbit, ORBIT_CHOICES) if args.orbit else st.orbit
    settings = st.settings(temperatures_C=temps, frequencies_Hz=freqs, amplitude_m=amp, orbit=reading)
    res = evaluate_designs([design], settings, params, eos=eos, ride_settings=cfg.model.ride.settings())
    conds = _condition_docs(res, settings)
    why = res.violations(0)
    doc = {
        "design": design, "L2": res.L2[0], "eos": eos, "charge": params.charge, "orbit": reading,
        "conditions": conds,
        **{o.name: getattr(res, o.name)[0] if full_study else None for o in OBJECTIVES},
        "feasible": bool(res.feasible[0]), "violations": why,
    }
    doc = jsonable(doc)
    if args.json:
        print(json.dumps(doc))
        return 0
    _print_evaluation(doc, st, full_study)
    return 0


def _orbits_note(c):
    """'  2 orbits: 7.73 / 1.13 from rest' for a condition with more than one orbit or a non-periodic one (RMS
    [m/s^2], largest first; a non-periodic entry with the spread of its windows' RMS: '8.18 non-periodic (sd
    0.12 over 9 windows)'), and '  8 of 15 starts failed' when some (not all) of its starts failed."""
    note = ""
    orbits = c["orbits"]
    if len(orbits) > 1 or any(o["orbit_periods"] == 0 for o in orbits):
        rms = " / ".join(_fmt(o["rms_acceleration"], ".3g")
                         + ("" if o["orbit_periods"] else
                            f" non-periodic (sd {_fmt(o['rms_spread'], '.2g')} over {o['n_windows']} windows)")
                         + (" from rest" if o["from_rest"] else "") for o in orbits)
        note += f"  {len(orbits)} orbit{'s' if len(orbits) > 1 else ''}: {rms}"
    if c["status"] == "ok" and c["n_failed_starts"]:
        note += f"  {c['n_failed_starts']} of {c['n_starts']} starts failed"
    return note


def _print_evaluation(doc, st, full_study):
    """The readable form of ``isu evaluate``: a table of the conditions, the objectives, feasibility and why."""
    from ...model.study import OBJECTIVES

    design = doc["design"]
    print(f"design  {', '.join(f'{k}={v:g}' for k, v in design.items())}   L2 = {_fmt(doc['L2'], '.5f')} m   "
          f"eos {doc['eos']}, charge {doc['charge']}, orbit {doc['orbit']}")
    print(f"{'T [degC]':>9} {'f [Hz]':>7} {'A [m]':>6} {'status':>7} {'RMS [m/s2]':>11} {'peak [m/s2]':>12} "
          f"{'max|Fcs| [N]':>13} {'w min [m]':>10} {'w max [m]':>10} {'stop [m]':>9}")
    for c in doc["conditions"]:
        print(f"{c['temperature_C']:9g} {c['frequency_Hz']:7g} {c['amplitude_m']:6g} {c['status']:>7} "
              f"{_fmt(c['rms_acceleration'], '11.4f')} {_fmt(c['peak_acceleration'], '12.3f')} "
              f"{_fmt(c['max_side_force'], '13.1f')} {_fmt(c['travel_min'], '10.4f')} {_fmt(c['travel_max'], '10.4f')} "
              f"{_fmt(c['stop_penetration'], '9.4f')}" + _orbits_note(c)
              + (f"  {c['message']}" if c["message"] else ""))
    why = "".join(f"; {v['message']}" if i else f" ({v['message']}" for i, v in enumerate(doc["violations"]))
    why += ")" if why else ""
    if full_study:
        print("   ".join(f"{o.label} = {_fmt(doc[o.name], '.6g')} {o.unit}" for o in OBJECTIVES)
              + f"   (lambda = {st.robustness_weight:g})   feasible: {doc['feasible']}{why}")
    else:
        print(f"feasible (these conditions only): {doc['feasible']}{why}")


def cmd_curves(args):
    import numpy as np

    from ...model.characteristics import static_curves

    design, cfg, params, eos = _model_inputs(args)
    T = parse_list("temperature", args.temperature, check=temperature_problem)[0]
    w = np.array(parse_list("points", args.points)) if args.points is not None else None
    c = static_curves(design, T, params, w=w, eos=eos)
    doc = jsonable({k: c[k] for k in ("w", "piston_travel", "rod_angle", "motion_ratio", "gas_pressure",
                                    "wheel_force", "side_force")})
    if args.json:
        print(json.dumps(doc))
        return 0
    print(f"{'w [m]':>8} {'dY [m]':>9} {'theta3 [rad]':>13} {'G [-]':>8} {'P_bb [MPa]':>11} {'P_ref [MPa]':>12} "
          f"{'F_wheel [N]':>12} {'F_cs [N]':>10}")
    for i in range(len(doc["w"])):
        g = doc["gas_pressure"]
        mpa = lambda v: None if v is None else v / 1e6
        print(f"{doc['w'][i]:8.4f} {_fmt(doc['piston_travel'][i], '9.5f')} {_fmt(doc['rod_angle'][i], '13.5f')} "
              f"{_fmt(doc['motion_ratio'][i], '8.4f')} {_fmt(mpa(g['bb'][i]), '11.4f')} "
              f"{_fmt(mpa(g['reference'][i]), '12.4f')} {_fmt(doc['wheel_force'][i], '12.1f')} "
              f"{_fmt(doc['side_force'][i], '10.1f')}")
    return 0


def cmd_damper(args):
    from ...model.characteristics import damper_curve

    design, cfg, params, _ = _model_inputs(args)
    v = parse_list("velocity", args.velocity)
    doc = jsonable({"velocity": v, "force": damper_curve(design, v, params)})
    if args.json:
        print(json.dumps(doc))
        return 0
    print(f"{'dY_dot [m/s]':>13} {'F_c [N]':>12}")
    for a, b in zip(doc["velocity"], doc["force"]):
        print(f"{a:13.4f} {b:12.1f}")
    return 0


def cmd_ride_limit(args):
    from . import cli_terrain

    design, cfg, params, eos = _model_inputs(args)
    return cli_terrain.cmd_ride_limit(args, design, cfg, params, eos)


def add_commands(sub):
    """The ISU's subcommands on the ``isu`` parser's subparsers ``sub``."""
    design_help = "L1=0.4,L3=0.23,Dz=0.003,Dd=0.005,n=3 (m, m, m, m, count)"

    e = sub.add_parser("evaluate", help="simulate one design under one condition or the config's nine")
    e.add_argument("--design", required=True, help=design_help)
    e.add_argument("--temperature", help="ambient temperature(s) [degC], comma-separated")
    e.add_argument("--frequency", help="road frequency(ies) [Hz], comma-separated")
    e.add_argument("--amplitude", help="road amplitude [m] (default: the config's)")
    e.add_argument("--eos", help=f"equation of state: {', '.join(EOS_CHOICES)}")
    e.add_argument("--charge", help=f"charge rule: {', '.join(CHARGE_CHOICES)}")
    e.add_argument("--orbit", help=f"reading of each condition: {', '.join(ORBIT_CHOICES)} (every steady state "
                                   "the grid of starts reaches, or the one from rest; default: the config's)")
    e.add_argument("--road", help="ISO 8608 class A..H: ride on random roads (MODEL.md 9) instead of the sinusoid")
    e.add_argument("--speed", help="vehicle speed(s) on the road [m/s], comma-separated")
    e.add_argument("--seeds", help="road seeds, comma-separated (default 1,2,3; figures pooled over them)")
    e.add_argument("--start", choices=("static", "level"), help="start of each road run, at rest: the static "
                   "position on the road (x_s(0) = z(0), MODEL.md 9; default) or over level ground (x_s(0) = 0)")
    e.add_argument("--config", help="YAML config (default: the built-in paper study; with a terrain section and "
                                    "no --frequency/--amplitude/--orbit, the terrain study)")
    e.add_argument("--json", action="store_true", help="print one JSON document")
    e.set_defaults(func=cmd_evaluate)

    rl = sub.add_parser("ride-limit", help="highest speed on a road class at which a_w stays at or below a limit")
    rl.add_argument("--design", required=True, help=design_help)
    rl.add_argument("--road", help="ISO 8608 class A..H (default: the config's, E)")
    rl.add_argument("--limit", help="a_w limit [m/s^2] (default 1.0)")
    rl.add_argument("--temperature", help="ambient temperature [degC] (default 20)")
    rl.add_argument("--speeds", help="grid of speeds [m/s], increasing, comma-separated (default 2,4,...,20)")
    rl.add_argument("--seeds", help="road seeds, comma-separated (default 1,2,3)")
    rl.add_argument("--start", choices=("static", "level"), help="start of each road run (as for evaluate)")
    rl.add_argument("--config", help="YAML config (its terrain section, if any)")
    rl.add_argument("--json", action="store_true", help="print one JSON document")
    rl.set_defaults(func=cmd_ride_limit)

    c = sub.add_parser("curves", help="static characteristics against wheel travel")
    c.add_argument("--design", required=True, help=design_help)
    c.add_argument("--temperature", required=True, help="gas temperature [degC]")
    c.add_argument("--points", help="wheel travels [m], comma-separated (default 200 over [L_RE, L_JA])")
    c.add_argument("--eos", help=f"equation of state of the forces: {', '.join(EOS_CHOICES)}")
    c.add_argument("--charge", help=f"charge rule: {', '.join(CHARGE_CHOICES)}")
    c.add_argument("--config")
    c.add_argument("--json", action="store_true")
    c.set_defaults(func=cmd_curves)

    d = sub.add_parser("damper", help="damping force at the piston against piston velocity")
    d.add_argument("--design", required=True, help=design_help)
    d.add_argument("--velocity", required=True, help="piston velocities [m/s], comma-separated")
    d.add_argument("--config")
    d.add_argument("--json", action="store_true")
    d.set_defaults(func=cmd_damper)
