"""The command line's values: one line of error for bad input (:class:`UsageError`), the parser of
comma-separated lists, and the number format of the printed tables."""
from __future__ import annotations

import math
import re



class UsageError(Exception):
    """Bad command-line input (one line)."""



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
