"""Free-surface detection by the centroid offset, seed eq. (10) (Hayashi 2008):

    r_g|a = sum_b r_b W_ab / sum_b W_ab,   surface  <=>  |r_a - r_g|a| > threshold * d

The sums include the particle itself and its fluid and wall neighbours
(wall particles fill the kernel next to a wall, so a particle lying against a
wall is not flagged for that reason alone).  The seed's threshold is 0.15
particle diameters.
"""
import math

from numba import njit, prange

from ..interface import FLUID
from .kernels import w_m4


@njit(cache=True)
def centroid_shift(pos, start, index, i, hk):
    """(sum_b W_ib (r_b - r_i), sum_b W_ib) over particle i's neighbourhood (itself,
    fluid and wall neighbours): the kernel centroid relative to r_i is the first
    divided by the second [m], and eq. (10)'s offset is its length."""
    support = 2.0 * hk
    sw = w_m4(0.0, hk)
    sx = 0.0
    sy = 0.0
    for k in range(start[i], start[i + 1]):
        j = index[k]
        dx = pos[j, 0] - pos[i, 0]
        dy = pos[j, 1] - pos[i, 1]
        r = math.sqrt(dx * dx + dy * dy)
        if r < support:
            w = w_m4(r, hk)
            sw += w
            sx += w * dx
            sy += w * dy
    return sx, sy, sw


@njit(cache=True, parallel=True)
def centroid_offset(pos, kind, start, index, hk, out):
    """|r_a - r_g|a| [m] for fluid rows (0 for wall rows)."""
    for i in prange(pos.shape[0]):
        if kind[i] != FLUID:
            out[i] = 0.0
            continue
        sx, sy, sw = centroid_shift(pos, start, index, i, hk)
        out[i] = math.sqrt(sx * sx + sy * sy) / sw


@njit(cache=True, parallel=True)
def flag_surface(offset, kind, threshold, flags):
    for i in prange(offset.shape[0]):
        flags[i] = 1 if (kind[i] == FLUID and offset[i] > threshold) else 0
