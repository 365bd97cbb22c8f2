"""What every report shares: a figure as PNG bytes, the Jinja2 environment of the templates, the table of
the stages' wall times."""
from __future__ import annotations

import io
import re

import pandas as pd
from jinja2 import Environment, PackageLoader, StrictUndefined
from markupsafe import Markup

from ..graph import stage_names
from .format import fmt, md_cell, pct

SPACES = re.compile(r"\s+")


def figure_png(fig, dpi):
    """PNG bytes of a figure."""
    buf = io.BytesIO()
    fig.savefig(buf, dpi=dpi, format="png", bbox_inches="tight")
    return buf.getvalue()


def _squash(text):
    """One line: runs of white space (the template's line breaks) to one space."""
    out = SPACES.sub(" ", str(text)).strip()
    return Markup(out) if isinstance(text, Markup) else out


def environment(html: bool) -> Environment:
    """The Jinja2 environment of the templates; autoescaping on for HTML."""
    env = Environment(loader=PackageLoader("pipeline", "templates"), autoescape=html, trim_blocks=True,
                      lstrip_blocks=True, keep_trailing_newline=True, undefined=StrictUndefined)
    env.filters.update(fmt=fmt, pct=pct, md_cell=md_cell, squash=_squash, g=lambda v: f"{v:g}")
    return env


def timings_table(manifest):
    """Wall time per recorded stage, in the graph's order, and their total."""
    t = manifest.get("timings", {})
    order = list(stage_names())
    names = [s for s in order if s in t] + [s for s in t if s not in order]
    rows = [{"stage": s, "wall time [s]": float(t[s])} for s in names]
    rows.append({"stage": "total (recorded stages)", "wall time [s]": float(sum(t[s] for s in names))})
    return pd.DataFrame(rows)
