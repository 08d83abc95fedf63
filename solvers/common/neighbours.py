"""O(N) neighbour search: a cell-linked list turned into a Verlet list.

Particles are binned into square cells of side ``radius / 2`` (counting sort,
O(N)); each particle's neighbours are the particles of the 5 x 5 block of
cells around it that lie closer than ``radius`` (the cells of a row of the
block are contiguous in the sorted order, so a row is one scan over
contiguous coordinates).  The result is a compressed list: the neighbours of
particle i are ``index[start[i]:start[i+1]]`` (self excluded; ``start`` int64,
``index`` int32).  Wall particles only list fluid neighbours: nothing is ever
summed over wall-wall pairs, and a wall particle with no fluid within
``radius`` has an empty list and costs nothing.

The list is built with ``radius = support + skin`` and reused while no
particle has moved more than ``skin / 2`` since the build (the correction
iterations of one step and usually several steps share one list).  Loops over
the list must give zero for a pair beyond the support (the kernels of
``common`` do, without a test: see ``density``).

Work is shared among threads by *rows*: the pair loops of ``common`` run over
an explicit list of the particles they compute (:func:`fluid_rows`, the fluid
particles; :func:`wall_rows`, the wall particles with a fluid neighbour), not
over every particle with a test of its kind.  Particles are stored in cell
order, so a range over all particles puts most fluid in one thread's half and
most wall in the other's (on the dam break, 1.02 times faster on two threads
than on one); a range over the fluid rows gives each thread the same number of
fluid particles.  A step loop carries the list and its rows as a
:class:`NeighbourList`.
"""
import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from ..interface import FLUID, WALL
from .step_checks import STATUS_LEFT_DOMAIN, STATUS_NONFINITE, STATUS_OK, outside_bounds

#: cells per list radius along each axis: cells of radius / 2, so a particle's
#: candidates are the 5 x 5 cells around its own (6.25 radius^2 of candidates
#: against 9 radius^2 for cells of the radius)
CELLS_PER_RADIUS = 2
#: the rows of the gathering pass are cut into this many chunks, one buffer each
GATHER_CHUNKS = 64


@njit(cache=True)
def _grid(pos, cell):
    """(xmin, ymin, 1/cell, nx, ny) of the cell grid covering ``pos``."""
    xmin = pos[0, 0]
    ymin = pos[0, 1]
    xmax = xmin
    ymax = ymin
    for i in range(pos.shape[0]):
        xmin = min(xmin, pos[i, 0])
        xmax = max(xmax, pos[i, 0])
        ymin = min(ymin, pos[i, 1])
        ymax = max(ymax, pos[i, 1])
    inv = 1.0 / cell
    return xmin, ymin, inv, int((xmax - xmin) * inv) + 1, int((ymax - ymin) * inv) + 1


@njit(cache=True)
def _cell(x, y, xmin, ymin, inv, nx, ny):
    return min(int((x - xmin) * inv), nx - 1), min(int((y - ymin) * inv), ny - 1)


@njit(cache=True)
def _bin(pos, mask, xmin, ymin, inv, nx, ny):
    """Counting sort of the particles with ``mask`` set by cell (row-major): (cstart, order,
    xs, ys); the particles of cell c are order[cstart[c]:cstart[c + 1]], and xs, ys their
    positions in that order (contiguous, for the scans)."""
    n = pos.shape[0]
    counts = np.zeros(nx * ny + 1, np.int64)
    for i in range(n):
        if mask[i]:
            cx, cy = _cell(pos[i, 0], pos[i, 1], xmin, ymin, inv, nx, ny)
            counts[cx + nx * cy + 1] += 1
    for c in range(nx * ny):
        counts[c + 1] += counts[c]
    fill = counts[:-1].copy()
    m = counts[nx * ny]
    order = np.empty(m, np.int32)
    xs = np.empty(m)
    ys = np.empty(m)
    for i in range(n):
        if mask[i]:
            cx, cy = _cell(pos[i, 0], pos[i, 1], xmin, ymin, inv, nx, ny)
            c = cx + nx * cy
            s = fill[c]
            order[s] = i
            xs[s] = pos[i, 0]
            ys[s] = pos[i, 1]
            fill[c] += 1
    return counts, order, xs, ys


@njit(cache=True)
def _count(xi, yi, cx, cy, reach, nx, ny, cstart, xs, ys, r2):
    """(how many candidates of the cells around (cx, cy) lie closer than sqrt(r2), how
    many candidates there are)."""
    k = 0
    c = 0
    for gy in range(max(cy - reach, 0), min(cy + reach + 1, ny)):
        row = nx * gy
        lo = cstart[row + max(cx - reach, 0)]
        hi = cstart[row + min(cx + reach + 1, nx)]     # the cells of a row are contiguous
        c += hi - lo
        for s in range(lo, hi):
            dx = xi - xs[s]
            dy = yi - ys[s]
            k += 1 if dx * dx + dy * dy < r2 else 0
    return k, c


@njit(cache=True)
def _gather(i, xi, yi, cx, cy, reach, nx, ny, cstart, order, xs, ys, r2, buf):
    """The neighbours of i into ``buf`` (returns how many).  Branch-free: every candidate
    is written at the next free slot and the slot advances only for a neighbour (a test
    that is taken by about half the candidates: as a branch it cost twice the count's
    scan); ``buf`` holds at least as many slots as there are candidates."""
    k = 0
    for gy in range(max(cy - reach, 0), min(cy + reach + 1, ny)):
        row = nx * gy
        lo = cstart[row + max(cx - reach, 0)]
        hi = cstart[row + min(cx + reach + 1, nx)]
        for s in range(lo, hi):
            dx = xi - xs[s]
            dy = yi - ys[s]
            j = order[s]
            buf[k] = j
            k += 1 if (dx * dx + dy * dy < r2 and j != i) else 0
    return k


@njit(cache=True, parallel=True)
def build_neighbour_list(pos, kind, radius):
    """Verlet list of all pairs closer than ``radius`` (no wall-wall pair): (start, index).

    Fluid rows scan every particle of their 5 x 5 cells; wall rows scan only the fluid
    particles there (a second sort of the fluid alone), and a wall with no fluid in its
    cells is not scanned at all.  A first pass counts each row's neighbours (the
    offsets of the compressed list), a second gathers them through a per-thread buffer."""
    n = pos.shape[0]
    reach = CELLS_PER_RADIUS
    xmin, ymin, inv, nx, ny = _grid(pos, radius / reach)
    fluid = kind == FLUID
    c_all, o_all, x_all, y_all = _bin(pos, kind >= 0, xmin, ymin, inv, nx, ny)
    c_fl, o_fl, x_fl, y_fl = _bin(pos, fluid, xmin, ymin, inv, nx, ny)
    r2 = radius * radius
    # the rows that can have neighbours: fluid, and walls with fluid in their cells
    keep = np.zeros(n, np.bool_)
    for i in prange(n):
        if fluid[i]:
            keep[i] = True
        else:
            cx, cy = _cell(pos[i, 0], pos[i, 1], xmin, ymin, inv, nx, ny)
            for gy in range(max(cy - reach, 0), min(cy + reach + 1, ny)):
                row = nx * gy
                if c_fl[row + min(cx + reach + 1, nx)] > c_fl[row + max(cx - reach, 0)]:
                    keep[i] = True
    rows = np.flatnonzero(keep).astype(np.int32)
    count = np.zeros(n + 1, np.int64)
    cand = np.zeros(rows.shape[0], np.int64)
    for a in prange(rows.shape[0]):
        i = rows[a]
        xi = pos[i, 0]
        yi = pos[i, 1]
        cx, cy = _cell(xi, yi, xmin, ymin, inv, nx, ny)
        if fluid[i]:     # itself among the candidates, at distance 0
            k, c = _count(xi, yi, cx, cy, reach, nx, ny, c_all, x_all, y_all, r2)
            k -= 1
        else:
            k, c = _count(xi, yi, cx, cy, reach, nx, ny, c_fl, x_fl, y_fl, r2)
        count[i + 1] = k
        cand[a] = c
    for i in range(n):
        count[i + 1] += count[i]
    index = np.empty(count[n], np.int32)
    # the rows in GATHER_CHUNKS contiguous chunks, one buffer each (prange shares the
    # chunks among the threads)
    m = rows.shape[0]
    chunks = min(GATHER_CHUNKS, max(m, 1))
    width = max(cand.max(), 1) if m > 0 else 1
    bufs = np.empty((chunks, width), np.int32)
    for b in prange(chunks):
        buf = bufs[b]
        for a in range(b * m // chunks, (b + 1) * m // chunks):
            i = rows[a]
            xi = pos[i, 0]
            yi = pos[i, 1]
            cx, cy = _cell(xi, yi, xmin, ymin, inv, nx, ny)
            if fluid[i]:
                k = _gather(i, xi, yi, cx, cy, reach, nx, ny, c_all, o_all, x_all, y_all, r2, buf)
            else:
                k = _gather(i, xi, yi, cx, cy, reach, nx, ny, c_fl, o_fl, x_fl, y_fl, r2, buf)
            s0 = count[i]
            for q in range(k):
                index[s0 + q] = buf[q]
    return count, index


@njit(cache=True)
def fluid_rows(kind):
    """The indices of the fluid particles (int32, ascending)."""
    return np.flatnonzero(kind == FLUID).astype(np.int32)


@njit(cache=True)
def wall_rows(kind, start):
    """The indices of the wall particles with at least one (fluid) neighbour in the list."""
    n = kind.shape[0]
    out = np.empty(n, np.int32)
    m = 0
    for i in range(n):
        if kind[i] == WALL and start[i + 1] > start[i]:
            out[m] = i
            m += 1
    return out[:m].copy()


@njit(cache=True)
def all_rows(kind, which):
    """The indices of the particles of kind ``which`` (int32, ascending)."""
    return np.flatnonzero(kind == which).astype(np.int32)


@njit(cache=True)
def cell_order(pos, cell):
    """A permutation that sorts particles by cell (row-major), for memory locality."""
    xmin, ymin, inv, nx, ny = _grid(pos, cell)
    order = _bin(pos, np.ones(pos.shape[0], np.bool_), xmin, ymin, inv, nx, ny)[1]
    return order.astype(np.int64)


@njit(cache=True)
def max_displacement(pos, ref, rows):
    """Largest distance a particle of ``rows`` has moved from ``ref`` (inf if any is non-finite).

    Serial and allocation-free: it is called twice per step, and a pass over N
    positions costs far less than one neighbour loop."""
    m2 = 0.0
    for a in range(rows.shape[0]):
        i = rows[a]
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


class NeighbourList(NamedTuple):
    """A Verlet list with the rows the pair loops compute, as the step loops carry it."""
    start: np.ndarray     # (N + 1,) int64: the neighbours of i are index[start[i]:start[i + 1]]
    index: np.ndarray     # (pairs,) int32
    fluid: np.ndarray     # the fluid rows (int32, ascending)
    walls: np.ndarray     # the wall rows with a fluid neighbour (int32, ascending)
    ref: np.ndarray       # (N, 2) the positions at the build [m]
    radius: float         # the list's radius (support + skin) [m]


@njit(cache=True)
def build_list(pos, kind, radius):
    """A :class:`NeighbourList` of the particles at ``pos``."""
    start, index = build_neighbour_list(pos, kind, radius)
    return NeighbourList(start, index, fluid_rows(kind), wall_rows(kind, start), pos.copy(), radius)


@njit(cache=True)
def refresh(nl, pos, kind, skin, bounds):
    """Keep a Verlet list valid: rebuild it if some fluid particle moved more than skin/2
    since the last build (the list's radius is support + skin); refuse non-finite
    positions and fluid outside ``bounds``.

    Returns (status, rebuilt 0/1, list), status from ``step_checks``."""
    moved = max_displacement(pos, nl.ref, nl.fluid)
    if not math.isfinite(moved):
        return STATUS_NONFINITE, 0, nl
    if moved <= 0.5 * skin:
        return STATUS_OK, 0, nl
    if outside_bounds(pos, kind, bounds):
        return STATUS_LEFT_DOMAIN, 0, nl
    return STATUS_OK, 1, build_list(pos, kind, nl.radius)
