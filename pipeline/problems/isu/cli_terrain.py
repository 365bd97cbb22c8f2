"""Command line of the terrain study (MODEL.md section 9): ``isu evaluate --road/--speed`` and ``isu ride-limit``.

``isu evaluate`` runs the terrain study instead of the sinusoid one when
``--road``, ``--speed`` or ``--seeds`` is given (one class, the speeds given or
the config's, at ``--temperature``, default 20 degC), or when the config has a
``terrain`` section and none of ``--frequency``, ``--amplitude``, ``--orbit``
is given (every condition of the section, with f1, f2 and feasibility).
Its ``--json`` prints per condition the figures of :data:`CONDITION_KEYS`,
pooled over the roads, and each road's a_w; bad input is one line and exit 2,
as for the other commands.
"""
from __future__ import annotations

import json

from ...cli_values import UsageError, parse_list
from ...cli_values import _fmt as _num
from ...jsonable import jsonable
from ...model.parameters import temperature_problem

#: Figures of each condition in ``isu evaluate --road ... --json``.
CONDITION_KEYS = ("rms_acceleration", "weighted_rms_acceleration", "weighted_rms_stderr", "vdv", "peak_acceleration",
                  "max_side_force", "travel_min", "travel_max", "stop_penetration", "stop_time_share")
ROAD_KEYS = ("rms_acceleration", "weighted_rms_acceleration", "vdv", "max_side_force", "stop_time_share")


def wants_terrain(args, cfg):
    """Whether ``isu evaluate`` runs the terrain study (module docstring)."""
    asked = any(getattr(args, k) is not None for k in ("road", "speed", "seeds", "start"))
    sine = any(getattr(args, k) is not None for k in ("frequency", "amplitude", "orbit"))
    return asked or (cfg.terrain is not None and not sine)


def _section(cfg):
    from .config import TerrainSection

    return cfg.terrain if cfg.terrain is not None else TerrainSection()


def _road(args):
    """``--road`` as a class letter, or None."""
    from ...model.terrain.road import CLASSES, check_class

    if args.road is None:
        return None
    try:
        return check_class(args.road)
    except ValueError:
        raise UsageError(f"--road: {args.road!r} is not an ISO 8608 class; choose from {', '.join(CLASSES)}")


def _seeds(args):
    """``--seeds`` as a list of int, or None."""
    if args.seeds is None:
        return None
    seeds = parse_list("seeds", args.seeds)
    bad = [s for s in seeds if s != int(s) or s < 0]
    if bad:
        raise UsageError(f"--seeds: {bad[0]:g} is not allowed: road seeds are integers >= 0")
    return [int(s) for s in seeds]


def _settings(args, cfg):
    """The terrain study's settings from the config's section and the command line's overrides."""
    sec = _section(cfg)
    changes = {"road_class": _road(args), "seeds": _seeds(args)}
    if args.speed is not None:
        changes["speeds"] = parse_list("speed", args.speed, positive=True)
    if args.temperature is not None:
        changes["temperatures_C"] = parse_list("temperature", args.temperature, check=temperature_problem)
    elif any(v is not None for v in changes.values()):  # a condition given on the command line: at 20 degC
        changes["temperatures_C"] = [20.0]
    return sec.settings(**changes), _numerics(args, sec)


def _numerics(args, sec):
    """The section's numerical settings, with ``--start`` instead of its start."""
    from dataclasses import replace

    num = sec.numerics()
    return num if args.start is None else replace(num, start=args.start)


def cmd_evaluate_terrain(args, design, cfg, params, eos):
    """``isu evaluate`` on roads: per condition the pooled figures, each road's, and (full study) f1, f2."""
    from ...model.terrain import evaluate_terrain

    settings, numerics = _settings(args, cfg)
    full_study = cfg.terrain is not None and all(getattr(args, k) is None for k in ("road", "speed", "seeds",
                                                                                      "temperature"))
    res = evaluate_terrain([design], settings, params, terrain=numerics, eos=eos)
    fig, runs, S = res.figures, res.runs, len(settings.seeds)
    conds = []
    for j, c in enumerate(res.conditions):
        roads = [{"seed": s, "status": str(runs.status[j * S + k]),
                  **{key: getattr(runs, key)[j * S + k] for key in ROAD_KEYS}} for k, s in enumerate(settings.seeds)]
        conds.append({"road_class": c.road_class, "speed_m_s": c.speed_m_s, "temperature_C": c.temperature_C,
                      **{key: getattr(fig, key)[j] for key in CONDITION_KEYS}, "status": str(fig.status[j]),
                      "message": str(fig.message[j]), "roads": roads})
    doc = jsonable({"design": design, "L2": res.L2[0], "eos": eos, "charge": params.charge,
                    "seeds": list(settings.seeds), "start": numerics.start, "step_s": numerics.step, "sample_rate_Hz": numerics.sample_rate, "t_settle_s": numerics.t_settle,
                    "t_window_s": numerics.t_window, "conditions": conds,
                    "f1": res.f1[0] if full_study else None, "f2": res.f2[0] if full_study else None,
                    "feasible": bool(res.feasible[0]), "message": str(res.message[0])})
    if args.json:
        print(json.dumps(doc))
        return 0
    _print(doc, settings, full_study)
    return 0


def _print(doc, settings, full_study):
    d = doc["design"]
    print(f"design  {', '.join(f'{k}={v:g}' for k, v in d.items())}   L2 = {_num(doc['L2'], '.5f')} m   "
          f"roads: seeds {', '.join(map(str, doc['seeds']))}, {doc['t_settle_s']:g} s + {doc['t_window_s']:g} s")
    print(f"{'class':>5} {'v [m/s]':>8} {'T [degC]':>9} {'status':>7} {'a_w [m/s2]':>11} {'+-':>7} {'RMS':>8} "
          f"{'VDV':>8} {'peak':>8} {'max|Fcs| [N]':>13} {'w min [m]':>10} {'w max [m]':>10} {'on stop':>8}")
    for c in doc["conditions"]:
        print(f"{c['road_class']:>5} {c['speed_m_s']:8g} {c['temperature_C']:9g} {c['status']:>7} "
              f"{_num(c['weighted_rms_acceleration'], '11.4f')} {_num(c['weighted_rms_stderr'], '7.4f')} "
              f"{_num(c['rms_acceleration'], '8.4f')} {_num(c['vdv'], '8.3f')} {_num(c['peak_acceleration'], '8.3f')} "
              f"{_num(c['max_side_force'], '13.1f')} {_num(c['travel_min'], '10.4f')} {_num(c['travel_max'], '10.4f')} "
              f"{_num(c['stop_time_share'], '8.4f')}" + (f"  {c['message']}" if c["message"] else ""))
    if full_study:
        print(f"f1 = mu + lambda sigma of a_w = {_num(doc['f1'], '.5g')} m/s^2 (lambda = {settings.robustness_weight:g})"
              f"   f2 = max |F_cs| = {_num(doc['f2'], '.5g')} N   feasible: {doc['feasible']}")
    else:
        print(f"feasible (these conditions only): {doc['feasible']}" + (f" ({doc['message']})" if doc["message"] else ""))


def cmd_ride_limit(args, design, cfg, params, eos):
    """``isu ride-limit``: the highest speed at which a_w stays at or below the limit (MODEL.md section 9)."""
    from ...model.terrain import ride_limit

    sec = _section(cfg)
    changes = {"limit_class": _road(args), "seeds": _seeds(args)}
    if args.limit is not None:
        changes["limit"] = parse_list("limit", args.limit, positive=True)[0]
    if args.temperature is not None:
        changes["limit_temperature_C"] = parse_list("temperature", args.temperature, check=temperature_problem)[0]
    if args.speeds is not None:
        v = parse_list("speeds", args.speeds, positive=True)
        if v != sorted(set(v)):
            raise UsageError(f"--speeds: {args.speeds!r}: the grid must increase")
        changes["limit_speeds"] = v
    settings, numerics = sec.settings(**changes), _numerics(args, sec)
    res = ride_limit([design], settings, params, terrain=numerics, eos=eos)
    doc = {"design": design, "road_class": settings.limit_class, "limit_m_s2": settings.limit,
           "temperature_C": settings.limit_temperature_C, "seeds": list(settings.seeds),
           "speed_limit_m_s": res.speed_limit[0], "speeds": res.speeds, "weighted_rms": res.weighted_rms[0]}
    if res.note[0]:
        doc["note"] = res.note[0]
    doc = jsonable(doc)
    if args.json:
        print(json.dumps(doc))
        return 0
    print(f"class {doc['road_class']}, {doc['temperature_C']:g} degC, a_w limit {doc['limit_m_s2']:g} m/s^2, "
          f"roads: seeds {', '.join(map(str, doc['seeds']))}")
    for v, a in zip(doc["speeds"], doc["weighted_rms"]):
        print(f"{v:8g} m/s  a_w {_num(a, '.4f')} m/s^2")
    lim = doc["speed_limit_m_s"]
    print(f"ride-limiting speed: {_num(lim, '.3f')} m/s" + (f" ({doc['note']})" if "note" in doc else ""))
    return 0
