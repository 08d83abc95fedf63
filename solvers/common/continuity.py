"""The SPH continuity equation (Monaghan 1992), the density rate of weakly
compressible SPH:

    d rho_a / dt = sum_b m_b (v_a - v_b) . grad_a W_ab          [kg m^-3 s^-1]

over fluid and wall neighbours (walls at rest, v_b = 0).  Unlike the
summation density it does not drop at a free surface, so a resting fluid
starts, and stays, at its reference density there.
"""
import math

from numba import prange

from ..interface import FLUID
from .compiled import compiled
from .kernels import PAIR_SUM, dw_m4


@compiled()
def continuity_pair(m_j, dwdr, r, dvx, dvy, dx, dy):
    """m_b v_ab . grad_a W_ab = m_b W'(r) (v_ab . r_ab) / r."""
    return m_j * dwdr / r * (dvx * dx + dvy * dy)


@compiled(parallel=True, fastmath=PAIR_SUM)
def continuity_rate(pos, vel, mass, kind, rows, start, index, hk, drho):
    """Writes d rho / dt into the rows given (the fluid rows) of ``drho``."""
    support2 = 4.0 * hk * hk
    for a in prange(rows.shape[0]):
        i = rows[a]
        s = 0.0
        for k in range(start[i], start[i + 1]):
            j = index[k]
            dx = pos[i, 0] - pos[j, 0]
            dy = pos[i, 1] - pos[j, 1]
            r2 = dx * dx + dy * dy
            if r2 < support2 and r2 > 0.0:
                r = math.sqrt(r2)
                uj = vel[j, 0] if kind[j] == FLUID else 0.0
                vj = vel[j, 1] if kind[j] == FLUID else 0.0
                s += continuity_pair(mass[j], dw_m4(r, hk), r, vel[i, 0] - uj, vel[i, 1] - vj, dx, dy)
        drho[i] = s
