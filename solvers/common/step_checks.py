"""What a compiled step loop checks after a step: are positions and velocities
finite, is every fluid particle inside the domain bounds, and the run-level
diagnostics that cost one pass over the particles (fluid kinetic energy, largest
fluid speed).

The status codes are shared by the step loops of every built-in backend and
are turned into :class:`~sphbench.solvers.interface.SimulationBlowUp`
messages by the backend.
"""
import math

from numba import prange

from ..interface import FLUID
from .compiled import compiled

STATUS_OK = 0
STATUS_NONFINITE = 1
STATUS_LEFT_DOMAIN = 3

#: the energy budget's margin, a fraction of the fluid's gravitational energy span (EnergyBudget)
ENERGY_MARGIN = 0.1


@compiled()
def outside_bounds(pos, kind, bounds):
    """True if some fluid particle lies outside (xmin, xmax, ymin, ymax) = ``bounds``."""
    for i in range(pos.shape[0]):
        if kind[i] == FLUID and not (bounds[0] <= pos[i, 0] <= bounds[1] and bounds[2] <= pos[i, 1] <= bounds[3]):
            return True
    return False


@compiled(parallel=True)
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


class EnergyBudget:
    """"Kinetic energy growing without a source", checked at each output frame.

    Without surface tension, the only mechanical energy a scene's fluid can draw on is its
    initial kinetic and gravitational energy: walls are still, viscosity and the correction
    only dissipate (the gravity ramp supplies less than its full-g potential).  So
    E(t) = E_k + E_g, E_g = -sum m g . r, may not rise above E(0) by more than
    ``ENERGY_MARGIN`` of the scale S = max(M |g| D, E_k(0)) of the initial fluid, D its extent
    along g.  A scene with surface tension (whose surface energy not every backend tracks), or
    with no scale (no gravity, at rest), is not checked (``active`` False).
    """

    def __init__(self, pos, vel, mass, fluid, gravity, surface_tension: bool, margin: float = ENERGY_MARGIN):
        import numpy as np

        self.fluid = np.asarray(fluid, dtype=bool)
        self.mass = np.asarray(mass, dtype=np.float64)[self.fluid]
        self.g = np.asarray(gravity, dtype=np.float64)
        self.margin = float(margin)
        p = np.asarray(pos)[self.fluid]
        self.e0 = self.energy(pos, vel)
        g = float(np.hypot(*self.g))
        along = p @ (self.g / g) if g > 0.0 and len(p) else np.zeros(len(p))
        span = float(along.max() - along.min()) if len(p) else 0.0     # the fluid's extent along g
        ke0 = float(0.5 * np.sum(self.mass * np.sum(np.asarray(vel)[self.fluid] ** 2, axis=1)))
        self.scale = max(float(self.mass.sum()) * g * span, ke0)
        self.active = (not surface_tension) and self.scale > 0.0 and len(p) > 0

    def energy(self, pos, vel) -> float:
        import numpy as np

        p, v = np.asarray(pos)[self.fluid], np.asarray(vel)[self.fluid]
        return float(0.5 * np.sum(self.mass * np.sum(v * v, axis=1)) - np.sum(self.mass * (p @ self.g)))

    def excess(self, pos, vel) -> float:
        """(E(t) - E(0)) / S: above ``margin`` the budget is broken."""
        return (self.energy(pos, vel) - self.e0) / self.scale if self.active else 0.0

    def broken(self, pos, vel) -> bool:
        return self.active and self.excess(pos, vel) > self.margin

    def blow_up(self, backend: str, pos, vel, t: float, step: int, partial):
        """The :class:`~sphbench.solvers.interface.SimulationBlowUp` of a broken budget."""
        from ..interface import SimulationBlowUp

        return SimulationBlowUp(
            f"{backend}: the fluid's kinetic and gravitational energy rose {self.excess(pos, vel):.3g} of its "
            f"scale above its initial value (margin {self.margin:g}; no source) at t = {t:.6g} s (step {step})",
            partial=partial, time=t, criterion="energy-growth", step=step, particles=None)
