"""Density by summation, seed eq. (1):  rho_a = sum_b m_b W(r_a - r_b, h)  [kg m^-3].

The sum runs over fluid and wall neighbours and includes the particle itself.
Only the rows given (the fluid rows, ``neighbours.fluid_rows``) are written.

The pair loops here and in the other modules of ``common`` are branch-free over
the listed neighbours: the kernel is zero beyond its support, so a neighbour in
the list's skin adds nothing, and no ``if r < support`` is needed.  On a
disordered flow that test is unpredictable (about a quarter of the listed pairs
lie in the skin): the hydrostatic tank at 40 after 2 s ran the summation at
6.2 ns per listed pair with it and 4.3 without (one core of this machine).
"""
import math

from numba import prange

from .compiled import compiled
from .kernels import PAIR_SUM, SIGMA_2D, m4_shape


@compiled(parallel=True, fastmath=PAIR_SUM)
def summation_density(pos, mass, rows, start, index, hk, rho):
    inv_h = 1.0 / hk
    cw = SIGMA_2D / (hk * hk)
    w0 = cw * m4_shape(0.0)
    for a in prange(rows.shape[0]):
        i = rows[a]
        xi = pos[i, 0]
        yi = pos[i, 1]
        s = 0.0
        for k in range(start[i], start[i + 1]):     # branch-free: W = 0 beyond the support
            j = index[k]
            dx = xi - pos[j, 0]
            dy = yi - pos[j, 1]
            s += mass[j] * m4_shape(math.sqrt(dx * dx + dy * dy) * inv_h)
        rho[i] = mass[i] * w0 + cw * s


@compiled(parallel=True, fastmath=PAIR_SUM)
def shepard_average(pos, mass, rho, f, rows, start, index, hk, out):
    """Kernel (Shepard) average of ``f`` on the rows given, self, fluid and wall
    neighbours included:  <f>_a = sum_b V_b f_b W_ab / sum_b V_b W_ab,  V = m / rho.
    Exact for a linear f where the kernel is full; other rows of ``out`` are not written."""
    inv_h = 1.0 / hk
    w0 = m4_shape(0.0)
    for a in prange(rows.shape[0]):
        i = rows[a]
        v = mass[i] / rho[i] * w0
        sw = v
        sf = v * f[i]
        for k in range(start[i], start[i + 1]):
            j = index[k]
            dx = pos[i, 0] - pos[j, 0]
            dy = pos[i, 1] - pos[j, 1]
            v = mass[j] / rho[j] * m4_shape(math.sqrt(dx * dx + dy * dy) * inv_h)
            sw += v
            sf += v * f[j]
        out[i] = sf / sw
