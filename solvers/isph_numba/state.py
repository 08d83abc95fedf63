"""What the compiled step loop of ``isph-numba`` carries: the particle state, the
settings of the step and the per-step log (the surface-tension work space is
``common.surface_tension.Capillary``, shared with ``wcsph-numba``).

The backend builds them once per run (``backend.py``); the loop (``stepper.py``)
reads them by name.  They are named tuples of arrays and numbers, which numba
compiles (and caches) like any argument.  A note for whoever adds a field: inside
a ``prange`` loop, write through a local array (``pos = parts.pos``), never through
the tuple (``parts.pos[i] += ...``): numba 0.68 compiled such a write to nothing
(no error) in a test here.
"""
from typing import NamedTuple

import numpy as np

#: Phases of a step timed by the loop (``StepLog.phase_ns``), in that order.
PHASES = ("neighbour_search", "explicit_terms", "surface", "correction", "update")
PHASE_NEIGHBOURS = 0
PHASE_EXPLICIT = 1
PHASE_SURFACE = 2
PHASE_CORRECTION = 3
PHASE_UPDATE = 4


class Particles(NamedTuple):
    """Every particle, fluid and wall, in cell order (the backend maps back)."""
    pos: np.ndarray        # (N, 2) [m]
    vel: np.ndarray        # (N, 2) [m s-1]
    mass: np.ndarray       # (N,) [kg m-1]
    kind: np.ndarray       # (N,) int8: FLUID or WALL
    rho0: np.ndarray       # (N,) reference density [kg m-3]
    mu: np.ndarray         # (N,) dynamic viscosity [Pa s] (zeros without viscosity)
    rho: np.ndarray        # (N,) constraint density of the fluid at the end of the step; rho0 on walls
    deficit: np.ndarray    # (N,) kernel-deficit compensation [kg m-3] (zeros when off)
    pressure: np.ndarray   # (N,) physical pressure recovered in the last step [Pa]
    surf: np.ndarray       # (N,) int8 free-surface flags of the correction


class StepSettings(NamedTuple):
    """The numbers of one run's steps (see ``stepper`` and ``density_correction``)."""
    dt: float
    gx: float
    gy: float
    gravity_ramp: float
    hk: float                  # kernel scale (support 2 hk) [m]
    skin: float                # Verlet skin [m]
    bounds: np.ndarray         # (xmin, xmax, ymin, ymax) [m]
    viscous: bool              # the viscosity module is on
    stages: int                # stages of the explicit terms: 4 (Jameson-Baker), 2 (its last two), 1 (Euler)
    av_alpha: float            # artificial viscosity (0 = off)
    av_c: float                # its sound speed [m s-1]
    alpha: float               # fictitious step dt* = alpha hk / c
    tol: float                 # density tolerance
    min_iterations: int
    max_iterations: int
    one_sided: bool
    surface_mode: int          # 0 rho0, 1 interior mean, 2 own (summation) density
    use_deficit: bool
    surface_threshold: float   # centroid offset of eq. (10) [m]
    grad_mode: int             # 0 M4, 1 Thomas-Couchman
    wall_gravity: bool         # Adami's hydrostatic term in the wall extrapolation
    rate_limit: bool
    faces: np.ndarray          # (F, 6) wall faces (wall contact and the safety net)
    contact: float             # wall-contact distance [m] (0 = off; ``common.wall_contact``)
    shifting: float            # particle-shifting coefficient A (0 = off; ``common.particle_shifting``)
    clearance: float           # safety net distance [m] (0 = off)
    wall_depth: float          # how far behind a face the safety net looks [m]


class StepLog(NamedTuple):
    """Per-step diagnostics (one entry a step) and the time spent in each phase."""
    time: np.ndarray
    dt: np.ndarray
    iterations: np.ndarray
    max_error: np.ndarray
    kinetic_energy: np.ndarray
    max_speed: np.ndarray
    guard_moves: np.ndarray
    contact_moves: np.ndarray      # wall-contact projections in the step
    contact_impulse_x: np.ndarray  # momentum the wall contact gave the fluid in the step [kg s-1] (per m of depth)
    contact_impulse_y: np.ndarray
    shift_max: np.ndarray          # the largest particle shift of the step [m]
    phase_ns: np.ndarray       # (len(PHASES),) int64, summed over the run


def step_log(n_steps: int) -> StepLog:
    return StepLog(*(np.zeros(n_steps) for _ in range(11)), np.zeros(len(PHASES), np.int64))
