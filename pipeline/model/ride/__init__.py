"""1-DOF ride model under sinusoidal road input (paper Eqs. 35-37, MODEL.md section 6).

``m_s x_s'' = F_wk(w, T0) + F_wc(w, w') + F_stop(w, w') - m_s g``, with the road
``q(t) = A sin(2 pi f t)``, the suspension travel ``w = q - x_s`` and a rigid
track. Each simulation starts from a state at phase 0 of the road (by
default at rest at the static position) and is run to its steady state by a
compiled (numba) fixed-step RK4 scheme over a whole batch of designs x
conditions x starts; the starts of a condition are grouped into the distinct
orbits they reach (MODEL.md section 6.1).

Modules, one per concept:

- :mod:`.columns`: layout of the kernel's parameter row (``C_*``) and
  per-period statistics (``S_*``);
- :mod:`.forces`: the compiled force law :func:`isu_forces` and its
  integrator :data:`ISU`;
- :mod:`.integrator`: :class:`Integrator`, the compiled RK4 period driver
  and trajectory recorder around any force law;
- :mod:`.stepping`: the RK4 step, its substeps at the law's kinks and the
  running statistics of a period;
- :mod:`.results`: :class:`RideSettings`, :class:`RideResult`, the status
  codes (:class:`Status`) and their messages;
- :mod:`.cases`: :func:`build_cases` packs designs and conditions into
  :class:`Cases`;
- :mod:`.steady`: the steady-state driver :func:`steady_states`,
  :func:`simulate_cases` and :func:`steady_trajectory`;
- :mod:`.history`: the runs' recent states and statistics, the forward
  convergence test;
- :mod:`.shooting`: Newton shooting on the k-period map;
- :mod:`.assignment`: early assignment of a condition's starts to known orbits;
- :mod:`.orbits`: the grid of starts per condition, grouped into orbits
  (:func:`condition_orbits`, :class:`OrbitTable`, :func:`basins`).
"""
from .cases import Cases, build_cases
from .columns import *  # noqa: F403 (the C_* and S_* indices, COLUMNS, STATS, N_COLS, N_STATS)
from .columns import __all__ as _column_names
from .forces import ISU, isu_forces
from .integrator import SUBSTEPS, Integrator
from .results import (ARM_VERTICAL, GAS_TABLE, GAS_VOLUME, INVALID_DESIGN, NO_PERIODIC, OK, REASONS, RESULT_FIELDS,
                      ROD_OPEN, STATUS_MESSAGES, RideResult, RideSettings, Status, reasons)
from .orbits import ENVELOPE, ConditionOrbits, OrbitTable, StartTable, basins, condition_orbits
from .assignment import SAME_ORBIT_TOL
from .steady import NONPERIODIC_PERIODS, simulate_cases, steady_states, steady_trajectory

#: The ISU integrator's compiled period driver and trajectory recorder.
advance = ISU.advance
trajectory = ISU.trajectory

__all__ = [
    *_column_names,
    "Cases", "build_cases", "ISU", "isu_forces", "SUBSTEPS", "Integrator",
    "OK", "ARM_VERTICAL", "ROD_OPEN", "GAS_VOLUME", "GAS_TABLE", "NO_PERIODIC", "INVALID_DESIGN", "Status",
    "STATUS_MESSAGES", "REASONS", "reasons", "RESULT_FIELDS", "RideResult", "RideSettings",
    "simulate_cases", "steady_states", "steady_trajectory", "advance", "trajectory", "NONPERIODIC_PERIODS",
    "SAME_ORBIT_TOL", "ENVELOPE", "ConditionOrbits", "OrbitTable", "StartTable", "basins", "condition_orbits",
]
