"""``--design`` of the ISU's commands: ``L1=0.4,L3=0.23,Dz=0.003,Dd=0.005,n=3`` -> a validated dict."""
from __future__ import annotations

from ...cli_values import UsageError, _number
from ...model.parameters import DESIGN_VARIABLES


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
