"""The paper's report of a run: its Figs. 7-15 and Tables 1-2 from the run's artifacts, and every number the
paper reports against ours (Sun, Chang, Kim, Appl. Sci. 2025).

Modules: :mod:`.build` (the figures and tables, assembled), :mod:`.render` (captions, the templates' context),
:mod:`.tables`, :mod:`.figures` (Figs. 13-15 and the fronts), :mod:`.model_figures` (the baseline's Figs.
7-12 and the basins), :mod:`.compare` (ours against the paper), :mod:`.audit` (the verified front against the
audit's).
"""
from .build import build_report

__all__ = ["build_report"]
