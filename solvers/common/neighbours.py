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
from numba import prange

from ..interface import FLUID, WALL
from .compiled import compiled
from .step_checks import STATUS_LEFT_DOMAIN, STATUS_NONFINITE, STATUS_OK, outside_bounds

#: cells per list radius along each axis: cells of radius / 2, so a particle's
#: candidates are the 5 x 5 cells around its own (6.25 radius^2 of candidates
#: against 9 radius^2 for cells of the radius)
CELLS_PER_RADIUS = 2
#: the rows of the gathering pass are cut into this many chunks, one buffer each
GATHER_CHUNKS = 64


@compiled(parallel=True)
def _grid(pos, cell):
    """(xmin, ymin, 1/cell, nx, ny) of the cell grid covering ``pos``."""
    xmin = pos[0, 0]
    ymin = pos[0, 1]
    xmax = xmin
    ymax = ymin
    for i in prange(pos.shape[0]):
        xmin = min(xmin, pos[i, 0])
        xmax = max(xmax, pos[i, 0])
        ymin = min(ymin, pos[i, 1])
        ymax = max(ymax, pos[i, 1])
    inv = 1.0 / cell
    return xmin, ymin, inv, int((xmax - xmin) * inv) + 1, int((ymax - ymin) * inv) + 1


@compiled()
def _cell(x, y, xmin, ymin, inv, nx, ny):
    return min(int((x - xmin) * inv), nx - 1), min(int((y - ymin) * inv), ny - 1)


@compiled(parallel=True)
def _cells(pos, xmin, ymin, inv, nx, ny):
    """The cell of every particle (row-major index)."""
    cid = np.empty(pos.shape[0], np.int64)
    for i in prange(pos.shape[0]):
        cx, cy = _cell(pos[i, 0], pos[i, 1], xmin, ymin, inv, nx, ny)
        cid[i] = cx + nx * cy
    return cid


@compiled()
def _bin(pos, cid, mask, ncells):
    """Counting sort of the particles with ``mask`` set by cell (``cid``): (cstart, order,
    xs, ys); the particles of cell c are order[cstart[c]:cstart[c + 1]], and xs, ys their
    positions in that order (contiguous, for the scans)."""
    n = pos.shape[0]
    counts = np.zeros(ncells + 1, np.int64)
    for i in range(n):
        if mask[i]:
            counts[cid[i] + 1] += 1
    for c in range(ncells):
        counts[c + 1] += counts[c]
    fill = counts[:-1].copy()
    m = counts[ncells]
    order = np.empty(m, np.int32)
    xs = np.empty(m)
    ys = np.empty(m)
    for i in range(n):
        if mask[i]:
            c = cid[i]
            s = fill[c]
            order[s] = i
            xs[s] = pos[i, 0]
            ys[s] = pos[i, 1]
            fill[c] += 1
    return counts, order, xs, ys


@compiled()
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


@compiled()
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


@compiled(parallel=True)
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
    cid = _cells(pos, xmin, ymin, inv, nx, ny)
    c_all, o_all, x_all, y_all = _bin(pos, cid, kind >= 0, nx * ny)
    c_fl, o_fl, x_fl, y_fl = _bin(pos, cid, fluid, nx * ny)
    r2 = radius * radius
    # the rows that can have neighbours: fluid, and walls with fluid in their cells
    keep = np.zeros(n, np.bool_)
    for i in prange(n):
        if not fluid[i]:
            cx, cy = _cell(pos[i, 0], pos[i, 1], xmin, ymin, inv, nx, ny)
            for gy in range(max(cy - reach, 0), min(cy + reach + 1, ny)):
                row = nx * gy
                if c_fl[row + min(cx + reach + 1, nx)] > c_fl[row + max(cx - reach, 0)]:
                    keep[i] = True
    # fluid rows and wall rows apart: a fluid row costs several times a wall row, and
    # the threads share each kind evenly only if each is a loop of its own
    groups = (np.flatnonzero(fluid).astype(np.int32), np.flatnonzero(keep).astype(np.int32))
    count = np.zeros(n + 1, np.int64)
    width = 1
    for g in range(2):
        rows = groups[g]
        cand = np.zeros(rows.shape[0], np.int64)
        for a in prange(rows.shape[0]):
            i = rows[a]
            xi = pos[i, 0]
            yi = pos[i, 1]
            cx, cy = _cell(xi, yi, xmin, ymin, inv, nx, ny)
            if g == 0:     # a fluid row: itself among the candidates, at distance 0
                k, c = _count(xi, yi, cx, cy, reach, nx, ny, c_all, x_all, y_all, r2)
                k -= 1
            else:
                k, c = _count(xi, yi, cx, cy, reach, nx, ny, c_fl, x_fl, y_fl, r2)
            count[i + 1] = k
            cand[a] = c
        if rows.shape[0] > 0:
            width = max(width, cand.max())
    for i in range(n):
        count[i + 1] += count[i]
    index = np.empty(count[n], np.int32)
    # each group's rows in GATHER_CHUNKS contiguous chunks, one buffer each (prange
    # shares the chunks among the threads)
    bufs = np.empty((GATHER_CHUNKS, width), np.int32)
    for g in range(2):
        rows = groups[g]
        m = rows.shape[0]
        chunks = min(GATHER_CHUNKS, max(m, 1))
        for b in prange(chunks):
            buf = bufs[b]
            for a in range(b * m // chunks, (b + 1) * m // chunks):
                i = rows[a]
                xi = pos[i, 0]
                yi = pos[i, 1]
                cx, cy = _cell(xi, yi, xmin, ymin, inv, nx, ny)
                if g == 0:
                    k = _gather(i, xi, yi, cx, cy, reach, nx, ny, c_all, o_all, x_all, y_all, r2, buf)
                else:
                    k = _gather(i, xi, yi, cx, cy, reach, nx, ny, c_fl, o_fl, x_fl, y_fl, r2, buf)
                s0 = count[i]
                for q in range(k):
                    index[s0 + q] = buf[q]
    return count, index


@compiled()
def fluid_rows(kind):
    """The indices of the fluid particles (int32, ascending)."""
    return np.flatnonzero(kind == FLUID).astype(np.int32)


@compiled()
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


@compiled()
def all_rows(kind, which):
    """The indices of the particles of kind ``which`` (int32, ascending)."""
    return np.flatnonzero(kind == which).astype(np.int32)


@compiled()
def cell_order(pos, cell):
    """A permutation that sorts particles by cell (row-major), for memory locality."""
    xmin, ymin, inv, nx, ny = _grid(pos, cell)
    cid = _cells(pos, xmin, ymin, inv, nx, ny)
    order = _bin(pos, cid, np.ones(pos.shape[0], np.bool_), nx * ny)[1]
    return order.astype(np.int64)


@compiled(parallel=True)
def max_displacement(pos, ref, rows):
    """Largest distance a particle of ``rows`` has moved from ``ref`` (inf if any is non-finite)."""
    m2 = 0.0
    bad = 0
    for a in prange(rows.shape[0]):
        i = rows[a]
        dx = pos[i, 0] - ref[i, 0]
        dy = pos[i, 1] - ref[i, 1]
        d2 = dx * dx + dy * dy
        if math.isfinite(d2):
            m2 = max(m2, d2)
        else:
            bad += 1
    return math.inf if bad > 0 else math.sqrt(m2)


@compiled(parallel=True)
def nearest_within(points, mask, queries, radius):
    """For each query point, the index of the nearest of the ``points`` with ``mask`` set
    within ``radius`` (-1 if none; a query with a NaN coordinate gets -1).  One sort of
    the points into cells of ``radius``, then each query scans its 3 x 3 cells."""
    nq = queries.shape[0]
    out = -np.ones(nq, np.int64)
    if points.shape[0] == 0 or not mask.any():
        return out
    sel = np.flatnonzero(mask)
    xmin, ymin, inv, nx, ny = _grid(points[sel], radius)
    cid = np.full(points.shape[0], -1, np.int64)
    for a in range(sel.shape[0]):
        i = sel[a]
        cx, cy = _cell(points[i, 0], points[i, 1], xmin, ymin, inv, nx, ny)
        cid[i] = cx + nx * cy
    cstart, order, xs, ys = _bin(points, cid, mask, nx * ny)
    r2 = radius * radius
    for q in prange(nq):
        x = queries[q, 0]
        y = queries[q, 1]
        if not (math.isfinite(x) and math.isfinite(y)):
            continue
        fx = (x - xmin) * inv
        fy = (y - ymin) * inv
        if fx < -1.0 or fy < -1.0 or fx > nx or fy > ny:
            continue
        cx = int(math.floor(fx))
        cy = int(math.floor(fy))
        best = r2
        for gy in range(max(cy - 1, 0), min(cy + 2, ny)):
            row = nx * gy
            lo = cstart[row + max(cx - 1, 0)]
            hi = cstart[row + min(cx + 2, nx)]
            for k in range(lo, hi):
                dx = xs[k] - x
                dy = ys[k] - y
                d2 = dx * dx + dy * dy
                if d2 < best:
                    best = d2
                    out[q] = order[k]
    return out


@compiled()
def with_rows(nl, kind):
    """The list with its rows recomputed for new particle kinds and the pairs kept: right
    when the pairs were searched with kinds that did not change (``pair_kind``: a thermal
    run's conducting particles, frozen or not)."""
    return NeighbourList(nl.start, nl.index, fluid_rows(kind), wall_rows(kind, nl.start), nl.ref, nl.radius,
                         nl.pair_kind)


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
    walls: np.ndarray     # the wall rows with a neighbour (int32, ascending)
    ref: np.ndarray       # (N, 2) the positions at the build [m]
    radius: float         # the list's radius (support + skin) [m]
    pair_kind: np.ndarray  # (N,) int8: the kinds the pairs were searched with (see build_list)


@compiled()
def build_list(pos, kind, radius, pair_kind=None):
    """A :class:`NeighbourList` of the particles at ``pos``: rows from ``kind``, pairs
    searched with ``pair_kind`` (default ``kind``).  A thermal run searches with
    conducting particles (fluid or frozen) as fluid, so that one list holds the flow's
    pairs and the conduction's (frozen-frozen, frozen-wall); a wall row of the flow then
    skips its wall neighbours by their kind."""
    pk = kind if pair_kind is None else pair_kind
    start, index = build_neighbour_list(pos, pk, radius)
    return NeighbourList(start, index, fluid_rows(kind), wall_rows(kind, start), pos.copy(), radius, pk)


@compiled()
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
    return STATUS_OK, 1, build_list(pos, kind, nl.radius, nl.pair_kind)
