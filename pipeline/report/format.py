"""Number formatting of the report, and a table as the templates see it."""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

MISSING = "–"  # a value that is absent or not finite
PLAIN_RANGE = (-3, 6)  # decimal exponents shown without scientific notation: [1e-3, 1e6)
NUMERIC_CELL = re.compile(r"[+\-–]?[\d.,eE+\-]*( %)?|yes|no")  # a cell the HTML aligns right


def is_number(v):
    """True for int and float values (numpy's included), False for bool."""
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


def finite(v):
    """True for a finite number."""
    return is_number(v) and math.isfinite(float(v))


def fmt(v, sig=4):
    """A number for a table: ``sig`` significant digits, no exponent between 1e-3 and 1e6."""
    if v is None:
        return MISSING
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        v = float(v)
        if not math.isfinite(v):
            return MISSING
        if v == 0.0:
            return "0"
        mag = math.floor(math.log10(abs(v)))
        if mag < PLAIN_RANGE[0] or mag >= PLAIN_RANGE[1]:
            return f"{v:.{sig - 1}e}"
        return f"{v:.{max(sig - 1 - mag, 0)}f}"
    return str(v)


def pct(v, digits=1):
    """A signed percentage, ``+12.3 %``; the missing mark when not finite."""
    return MISSING if not finite(v) else f"{float(v) + 0.0:+.{digits}f} %"  # + 0.0: no "-0.0"


def sig(n):
    """A formatter with ``n`` significant digits."""
    return lambda v: fmt(v, n)


def seconds(v):
    """A wall time, two decimals."""
    return f"{v:.2f}"


@dataclass
class TableView:
    """A table with its cells already formatted, for the templates.

    Attributes
    ----------
    caption : str
    head : list of str
    rows : list of list of str
    text : list of bool
        Per column: holds text (aligned left in HTML) rather than numbers.
    """

    caption: str
    head: list
    rows: list
    text: list


def table_view(frame, caption="", formats=None):
    """Format every cell of ``frame`` (``formats``: column -> callable(value) -> str, default :func:`fmt`)."""
    formats = formats or {}
    head = [str(c) for c in frame.columns]
    rows = [[formats.get(c, fmt)(v) for c, v in zip(frame.columns, rec)] for rec in frame.itertuples(index=False)]
    text = [any(not NUMERIC_CELL.fullmatch(r[j]) for r in rows) for j in range(len(head))]
    return TableView(caption, head, rows, text)


def md_cell(s):
    """A Markdown table cell: pipes escaped, on one line."""
    return str(s).replace("|", "\\|").replace("\n", " ")
