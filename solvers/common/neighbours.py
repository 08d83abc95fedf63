"""O(N) neighbour search: a cell-linked list turned into a Verlet list.

Particles are binned into square cells of side >= ``radius`` (counting sort,
O(N)); each particle's neighbours are the particles of the 3 x 3 block of
cells around it that lie closer than ``radius``.  The result is a compressed
list: the neighbours of particle i are ``index[start[i]:start[i+1]]`` (self
excluded).  Wall particles only list fluid neighbours: nothing is ever summed
over wall-wall pairs.

The list is built with ``radius = support + skin`` and reused while no
particle has moved more than ``skin / 2`` since the build (the correction
iterations of one step and usually several steps share one list).  Callers
must still test ``r < support`` inside their loops.
"""
import math

import numpy as np
from numba import njit, prange

from ..interface import WALL
from .step_checks import STATUS_LEFT_DOMAIN, STATUS_NONFINITE, STATUS_OK, outside_bounds


@njit(cache=True)
def _bin(pos, cell):
    n = pos.shape[0]
    xmin = pos[0, 0]
    ymin = pos[0, 1]
    xmax = xmin
    ymax = ymin
    for i in range(n):
        xmin = min(xmin, pos[i, 0])
        xmax = max(xmax, pos[i, 0])
        ymin = min(ymin, pos[i, 1])
        ymax = max(ymax, pos[i, 1])
    nx = int((xmax - xmin) / cell) + 1
    ny = int((ymax - ymin) / cell) + 1
    cid = np.empty(n, np.int64)
    counts = np.zeros(nx * ny + 1, np.int64)
    for i in range(n):
        cx = int((pos[i, 0] - xmin) / cell)
        cy = int((pos[i, 1] - ymin) / cell)
        c = cx + nx * cy
        cid[i] = c
        counts[c + 1] += 1
    for c in range(nx * ny):
        counts[c + 1] += counts[c]
    fill = counts[:-1].copy()
    order = np.empty(n, np.int64)
    for i in range(n):
        c = cid[i]
        order[fill[c]] = i
        fill[c] += 1
    return xmin, ymin, nx, ny, counts, order


@njit(cache=True, parallel=True)
def build_neighbour_list(pos, kind, radius):
    """Verlet list of all pairs closer than ``radius``: returns (start, index)."""
    n = pos.shape[0]
    xmin, ymin, nx, ny, cstart, order = _bin(pos, radius)
    r2 = radius * radius
    count = np.zeros(n + 1, np.int64)
    for i in prange(n):
        cx = int((pos[i, 0] - xmin) / radius)
        cy = int((pos[i, 1] - ymin) / radius)
        k = 0
        for gy in range(max(cy - 1, 0), min(cy + 2, ny)):
            for gx in range(max(cx - 1, 0), min(cx + 2, nx)):
                c = gx + nx * gy
                for s in range(cstart[c], cstart[c + 1]):
                    j = order[s]
                    if j == i or (kind[i] == WALL and kind[j] == WALL):
                        continue
                    dx = pos[i, 0] - pos[j, 0]
                    dy = pos[i, 1] - pos[j, 1]
                    if dx * dx + dy * dy < r2:
                        k += 1
        count[i + 1] = k
    for i in range(n):
        count[i + 1] += count[i]
    index = np.empty(count[n], np.int64)
    for i in prange(n):
        cx = int((pos[i, 0] - xmin) / radius)
        cy = int((pos[i, 1] - ymin) / radius)
        k = count[i]
        for gy in range(max(cy - 1, 0), min(cy + 2, ny)):
            for gx in range(max(cx - 1, 0), min(cx + 2, nx)):
                c = gx + nx * gy
                for s in range(cstart[c], cstart[c + 1]):
                    j = order[s]
                    if j == i or (kind[i] == WALL and kind[j] == WALL):
                        continue
                    dx = pos[i, 0] - pos[j, 0]
                    dy = pos[i, 1] - pos[j, 1]
                    if dx * dx + dy * dy < r2:
                        index[k] = j
                        k += 1
    return count, index


@njit(cache=True)
def cell_order(pos, cell):
    """A permutation that sorts particles by cell (row-major), for memory locality."""
    _, _, _, _, _, order = _bin(pos, cell)
    return order


@njit(cache=True)
def max_displacement(pos, ref, kind):
    """Largest distance a non-wall particle has moved from ``ref`` (inf if any is non-finite).

    Serial and allocation-free: it is called twice per step, and a pass over N
    positions costs far less than one neighbour loop."""
    n = pos.shape[0]
    m2 = 0.0
    for i in range(n):
        if kind[i] != WALL:
            dx = pos[i, 0] - ref[i, 0]
            dy = pos[i, 1] - ref[i, 1]
            d2 = dx * dx + dy * dy
            if not math.isfinite(d2):
                return math.inf
            if d2 > m2:
                m2 = d2
    return math.sqrt(m2)


def brute_force_pairs(pos: np.ndarray, kind: np.ndarray, radius: float) -> set[tuple[int, int]]:
    """All (i, j) with |r_i - r_j| < radius, i != j, no wall-wall pair: the O(N^2) reference."""
    d = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=-1)
    ww = (kind[:, None] == WALL) & (kind[None, :] == WALL)
    mask = (d < radius) & ~ww
    np.fill_diagonal(mask, False)
    return set(zip(*np.nonzero(mask)))


@njit(cache=True)
def refresh_neighbour_list(pos, kind, pos_ref, start, index, support, skin, bounds):
    """Keep a Verlet list valid: rebuild it (radius support + skin) if some particle
    moved more than skin/2 since the last build (``pos_ref``, updated on a rebuild);
    refuse non-finite positions and fluid outside ``bounds``.

    Returns (status, rebuilt 0/1, start, index), status from ``step_checks``."""
    moved = max_displacement(pos, pos_ref, kind)
    if not math.isfinite(moved):
        return STATUS_NONFINITE, 0, start, index
    if moved <= 0.5 * skin:
        return STATUS_OK, 0, start, index
    if outside_bounds(pos, kind, bounds):
        return STATUS_LEFT_DOMAIN, 0, start, index
    start, index = build_neighbour_list(pos, kind, support + skin)
    pos_ref[:, :] = pos
    return STATUS_OK, 1, start, index
