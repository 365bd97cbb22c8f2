"""The command line's values: one line of error for bad input (:class:`UsageError`), the parsers of
``--design`` and of comma-separated lists, and the number format of the printed tables."""
from __future__ import annotations

import math
import re

from .model.parameters import DESIGN_VARIABLES


class UsageError(Exception):
    """Bad command-line input (one line)."""



def parse_design(text: str) -> dict:
    """``L1=0.4,L3=0.23,Dz=0.003,Dd=0.005,n=3`` -> dict (validated)."""
    out = {}
    for item in filter(None, (s.strip() for s in text.split(","))):
        if "=" not in item:
            raise UsageError(f"--design: {item!r} is not KEY=VALUE; expected {','.join(k + '=...' for k in DESIGN_VARIABLES)}")
        key, value = (s.strip() for s in item.split("=", 1))
        if key not in DESIGN_VARIABLES:
            raise UsageError(f"--design: unknown key {key!r}; allowed: {', '.join(DESIGN_VARIABLES)}")
        if key in out:
            raise UsageError(f"--design: {key} is given twice ({key}={out[key]:g} and {key}={value}); give it once")
        num = _number(f"--design: {key}={value!r}", value)
        if key == "n":
            if num != int(num) or num < 1:
                raise UsageError(f"--design: n={value!r}: must be a positive integer (number of orifices)")
            num = int(num)
        elif num <= 0:
            raise UsageError(f"--design: {key}={value!r}: must be > 0 (a length or diameter in m)")
        out[key] = num
    missing = [k for k in DESIGN_VARIABLES if k not in out]
    if missing:
        raise UsageError(f"--design: missing {', '.join(missing)}; expected {','.join(k + '=...' for k in DESIGN_VARIABLES)}")
    return out


def _number(label, text):
    """A finite float, or a UsageError that starts with ``label``."""
    try:
        v = float(text)
    except ValueError:
        raise UsageError(f"{label} is not a number") from None
    if not math.isfinite(v):
        raise UsageError(f"{label}: must be finite")
    return v


def parse_list(name, text, positive=False, check=None):
    """Comma-separated finite numbers; ``check(v)`` returns why a value is not allowed (or None)."""
    values = []
    for item in filter(None, (s.strip() for s in str(text).split(","))):
        v = _number(f"--{name}: {item!r}", item)
        if positive and not v > 0:
            raise UsageError(f"--{name}: {item!r}: must be > 0")
        why = check(v) if check is not None else None
        if why:
            raise UsageError(f"--{name}: {item!r}: {why}")
        values.append(v)
    if not values:
        raise UsageError(f"--{name}: no value given")
    return values


def _choice(name, value, allowed):
    if value not in allowed:
        raise UsageError(f"--{name}: {value!r} is not allowed; choose from {', '.join(allowed)}")
    return value


def _fmt(v, spec):
    if v is None:
        width = re.match(r"\d*", spec).group(0)
        return f"{'-':>{width or 1}}"
    return format(v, spec)
