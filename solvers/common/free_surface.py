"""Free-surface detection by the centroid offset, seed eq. (10) (Hayashi 2008):

    r_g|a = sum_b r_b W_ab / sum_b W_ab,   surface  <=>  |r_a - r_g|a| > threshold * d

The sums include the particle itself and its fluid and wall neighbours
(wall particles fill the kernel next to a wall, so a particle lying against a
wall is not flagged for that reason alone).  The seed's threshold is 0.15
particle diameters.
"""
import math

from numba import prange

from ..interface import FLUID
from .compiled import compiled
from .kernels import PAIR_SUM, m4_shape


@compiled(fastmath=PAIR_SUM)
def centroid_shift(pos, start, index, i, hk):
    """(sum_b W_ib (r_b - r_i), sum_b W_ib) over particle i's neighbourhood (itself,
    fluid and wall neighbours), in units of sigma / h_k^2 (they cancel in the
    centroid): the kernel centroid relative to r_i is the first divided by the
    second [m], and eq. (10)'s offset is its length."""
    inv_h = 1.0 / hk
    sw = m4_shape(0.0)
    sx = 0.0
    sy = 0.0
    for k in range(start[i], start[i + 1]):     # branch-free (see ``density``)
        j = index[k]
        dx = pos[j, 0] - pos[i, 0]
        dy = pos[j, 1] - pos[i, 1]
        w = m4_shape(math.sqrt(dx * dx + dy * dy) * inv_h)
        sw += w
        sx += w * dx
        sy += w * dy
    return sx, sy, sw


@compiled(parallel=True, fastmath=PAIR_SUM)
def centroid_offset(pos, rows, start, index, hk, out):
    """|r_a - r_g|a| [m] of the rows given (the fluid rows)."""
    for a in prange(rows.shape[0]):
        i = rows[a]
        sx, sy, sw = centroid_shift(pos, start, index, i, hk)
        out[i] = math.sqrt(sx * sx + sy * sy) / sw


@compiled(parallel=True)
def flag_surface(offset, kind, threshold, flags):
    for i in prange(offset.shape[0]):
        flags[i] = 1 if (kind[i] == FLUID and offset[i] > threshold) else 0
