"""What a compiled step loop checks after a step: are positions and velocities
finite, is every fluid particle inside the domain bounds, and the run-level
diagnostics that cost one pass over the particles (fluid kinetic energy, largest
fluid speed).

The status codes are shared by the step loops of every built-in backend and
are turned into :class:`~sphbench.solvers.interface.SimulationBlowUp`
messages by the backend.
"""
import math

from numba import njit, prange

from ..interface import FLUID

STATUS_OK = 0
STATUS_NONFINITE = 1
STATUS_LEFT_DOMAIN = 3


@njit(cache=True)
def outside_bounds(pos, kind, bounds):
    """True if some fluid particle lies outside (xmin, xmax, ymin, ymax) = ``bounds``."""
    for i in range(pos.shape[0]):
        if kind[i] == FLUID and not (bounds[0] <= pos[i, 0] <= bounds[1] and bounds[2] <= pos[i, 1] <= bounds[3]):
            return True
    return False


@njit(cache=True, parallel=True)
def fluid_stats(pos, vel, mass, rows, bounds):
    """(kinetic energy [J m-1], largest speed [m s-1], all finite, all inside the bounds)
    over the rows given (the fluid rows)."""
    ke = 0.0
    vmax = 0.0
    bad = 0
    out = 0
    for a in prange(rows.shape[0]):
        i = rows[a]
        u = vel[i, 0]
        v = vel[i, 1]
        s2 = u * u + v * v
        if math.isfinite(s2) and math.isfinite(pos[i, 0]) and math.isfinite(pos[i, 1]):
            ke += 0.5 * mass[i] * s2
            vmax = max(vmax, math.sqrt(s2))
            if pos[i, 0] < bounds[0] or pos[i, 0] > bounds[1] or pos[i, 1] < bounds[2] or pos[i, 1] > bounds[3]:
                out += 1
        else:
            bad += 1
    return ke, vmax, bad == 0, out == 0


def offending_particles(criterion: str, pos, vel, fluid, bounds, density_error=None, tol=None):
    """How many fluid particles (boolean mask ``fluid``) break ``criterion`` (one of
    ``interface.BLOWUP_CRITERIA``) in the state given, for the blow-up's record; None where
    a count has no meaning (a collapsed time step).  ``density_error``: (rho - rho0) / rho0 of
    every particle, with ``tol``, for a correction that did not converge."""
    import numpy as np

    p, v = pos[fluid], vel[fluid]
    finite = np.isfinite(p).all(axis=1) & np.isfinite(v).all(axis=1)
    if criterion == "non-finite":
        return int(np.count_nonzero(~finite))
    if criterion == "left-domain":
        x, y = p[finite, 0], p[finite, 1]
        return int(np.count_nonzero((x < bounds[0]) | (x > bounds[1]) | (y < bounds[2]) | (y > bounds[3])))
    if criterion == "correction-not-converged" and density_error is not None and tol is not None:
        return int(np.count_nonzero(np.abs(density_error[fluid]) > tol))
    return None
