"""Particle shifting: a remedy for particle disorder that adds no viscosity.

After Lind et al. (2012, J. Comput. Phys. 231, 1499-1523), with the diffusion coefficient of
Skillen et al. (2013, Comput. Methods Appl. Mech. Engrg. 265, 163-173): each fluid particle is
moved down the gradient of the particle concentration C,

    dr_a = - D_a grad C_a,    grad C_a = sum_b (m_b / rho_b) grad_a W_ab   (fluid and wall b),
    D_a  = A h_k |v_a| dt,

a displacement that is not a motion of the fluid: it is made after the velocity is taken
(``isph-numba``: after eq. 9), so it carries no momentum and no viscosity.  At the free
surface grad C points out of the fluid whatever the order of the particles; Lind et al.
keep only the tangential part there, which for a shift along grad C is none: surface
particles (the centroid-offset flags of ``free_surface``) are not shifted.  The
velocities are not re-interpolated to the shifted positions (Lind et al.'s Taylor
correction; with D proportional to |v| dt the shift is a fraction of a step's travel).
"""
import math

from numba import prange

from .compiled import compiled
from .kernels import SIGMA_2D, m4_slope


@compiled(parallel=True)
def shift_particles(pos, vel, mass, rho, surf, rows, start, index, hk, coefficient, dt, grad):
    """Shift the rows given (the fluid rows) as in the module notes; ``surf`` flags surface
    particles (not shifted); ``grad`` (N, 2) is a work array (grad C).  Returns the largest
    shift [m].  Two passes (the gradients at the unshifted positions, then the shifts), so the
    result does not depend on the order of the rows."""
    inv_h = 1.0 / hk
    cdw = SIGMA_2D / (hk * hk * hk)
    n = rows.shape[0]
    for a in prange(n):
        i = rows[a]
        gx = 0.0
        gy = 0.0
        if surf[i] == 0:
            for k in range(start[i], start[i + 1]):
                j = index[k]
                dx = pos[i, 0] - pos[j, 0]
                dy = pos[i, 1] - pos[j, 1]
                r = math.sqrt(dx * dx + dy * dy)
                if r > 0.0:
                    g = mass[j] / rho[j] * m4_slope(r * inv_h) / r
                    gx += g * dx
                    gy += g * dy
        grad[i, 0] = cdw * gx
        grad[i, 1] = cdw * gy
    largest = 0.0
    for a in prange(n):
        i = rows[a]
        d = coefficient * hk * math.sqrt(vel[i, 0] * vel[i, 0] + vel[i, 1] * vel[i, 1]) * dt
        sx = -d * grad[i, 0]
        sy = -d * grad[i, 1]
        pos[i, 0] += sx
        pos[i, 1] += sy
        largest = max(largest, math.sqrt(sx * sx + sy * sy))
    return largest
