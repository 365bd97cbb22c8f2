"""Ride on ISO 8608 random roads rated by ISO 2631-1 (MODEL.md section 9), a second study beside the paper's.

Modules, one per concept:

- :mod:`.road`: ISO 8608 classes, the seeded sum of cosines, its table and interpolation;
- :mod:`.weighting`: the ISO 2631-1 Wk weighting (SciPy filter design, second-order sections);
- :mod:`.kernel`: the compiled RK4 ride on a road over a batch of runs (the sinusoid study's force law);
- :mod:`.runs`: :class:`TerrainSettings`, :func:`simulate_roads` (one run per design x condition x road), :class:`RoadRuns`;
- :mod:`.study`: pooling over roads, the terrain study's objectives (:func:`evaluate_terrain`) and the
  ride-limiting speed (:func:`ride_limit`);
- :mod:`.scipy_ref`: a plain solve_ivp ride on the exact sum of cosines, the kernel's reference.
"""
from .road import CLASSES, check_class, profile, psd, road_table
from .runs import FIGURE_NAMES, RoadRuns, TerrainSettings, run_cases, simulate_roads
from .study import (RideLimit, TerrainCondition, TerrainStudyResult, TerrainStudySettings, evaluate_terrain,
                    limit_speed, pool_roads, ride_limit)
