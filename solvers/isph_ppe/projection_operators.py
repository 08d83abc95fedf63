"""The discrete operators of ``isph-ppe``'s projection, compiled: the pressure gradient as a
sparse matrix, the Morris Laplacian, the walls' extrapolation, and small pair sums.

Notation: the pressure columns are the neighbour list's fluid rows 0 .. n_f - 1, then its
wall rows (``local``: particle -> column, -1 for none); V_j the particle volumes; the kernel
gradient grad_i W_ij = W'(r) (r_i - r_j) / r of the M4 spline (or its Thomas-Couchman form,
``grad_mode`` 1: monotone inside q < 2/3, which keeps nearest neighbours from pairing, see
``common.kernels``).

Gradient (the symmetric form of Cummins & Rudman 1999, eq. 13 with V_j), a row per fluid
particle, a column per fluid and wall pressure:

    (G p)_i = sum_j V_j (p_i + p_j) grad_i W_ij,    j over fluid and wall neighbours.

It is minus the adjoint of the divergence at every pressure column (fluid and walls)

    (D u)_i = sum_j V_j (u_j - u_i) . grad_i W_ij,     walls at rest (u_w = 0),

in the volume-weighted inner products: sum_k V_k (G p)_k . u_k = - sum_i V_i p_i (D u)_i
(``tests/test_isph_ppe.py`` checks what follows from it: the composite Laplacian D R^-1 G,
R = diag rho0, makes the projection exact, and K >= D R^-1 G keeps it from adding kinetic
energy).  Options of ``gradient_matrix``: rows flagged there take the kernel-corrected
difference form instead (Bonet & Lok 1999; ``surface_gradient = "corrected"``), wall columns
with a normal the normal part only (``wall_constraint = "normal"``): both break the adjoint.

Morris Laplacian (Morris, Fox & Zhu 1997; Cummins & Rudman 1999 eq. 19, Brookshaw's form), in
the symmetric graph form times -V_i (``morris_matrix``):

    (L p)_i = sum_j w_ij (p_i - p_j),   w_ij = 2 V_i V_j |r_ij . grad_i W_ij| / ((r_ij^2 + eta^2) rho0_ij),

eta = 0.01 h_k, over the fluid and wall neighbours that have a column.
"""
import math

import numpy as np
from numba import njit, prange

from ..interface import FLUID
from ..common.kernels import PAIR_SUM, SIGMA_2D, m4_shape, m4_slope, pressure_slope

#: the regularisation of the Morris Laplacian's 1 / r^2, a fraction of h_k (as ``common.viscosity``)
ETA = 0.01


@njit(cache=True, parallel=True)
def _neighbour_counts(pos, kind, local, rows, start, index, hk, fluid_only, size):
    """1 + the neighbours within the support that have a column (``local`` >= 0; fluid only when
    ``fluid_only``) of each row."""
    reach2 = 4.0 * hk * hk
    for a in prange(rows.shape[0]):
        i = rows[a]
        c = 1
        for k in range(start[i], start[i + 1]):
            j = index[k]
            if j == i or local[j] < 0 or (fluid_only and kind[j] != FLUID):
                continue
            dx = pos[i, 0] - pos[j, 0]
            dy = pos[i, 1] - pos[j, 1]
            if dx * dx + dy * dy < reach2:
                c += 1
        size[a] = c


@njit(cache=True)
def _row_pointers(size):
    indptr = np.zeros(size.shape[0] + 1, np.int64)
    for a in range(size.shape[0]):
        indptr[a + 1] = indptr[a] + size[a]
    return indptr


@njit(cache=True, parallel=True, fastmath=PAIR_SUM)
def gradient_matrix(pos, kind, volume, local, flags, wall_normal, rows, start, index, hk, grad_mode):
    """G of the module notes in CSR form, (indptr, indices, gx, gy): a row per fluid row, a
    column per particle with a ``local`` number (the fluid, then the walls that carry a
    pressure); the diagonal entry first in each row.  The rows flagged in ``flags`` (the free
    surface's) take the kernel-corrected difference form L_i sum_j V_j (p_j - p_i) grad_i W_ij
    instead (Bonet & Lok 1999), exact for a linear field on their one-sided support.  A wall
    column whose ``wall_normal`` is not zero takes the normal part of the kernel gradient,
    (n_w . V_w grad_i W_iw) n_w: the adjoint of a wall constraint on the normal velocity alone."""
    n = rows.shape[0]
    size = np.empty(n, np.int64)
    _neighbour_counts(pos, kind, local, rows, start, index, hk, False, size)
    indptr = _row_pointers(size)
    nnz = indptr[n]
    indices = np.empty(nnz, np.int32)
    gxs = np.empty(nnz)
    gys = np.empty(nnz)
    inv_h = 1.0 / hk
    cdw = SIGMA_2D / (hk * hk * hk)
    reach2 = 4.0 * hk * hk
    for a in prange(n):
        i = rows[a]
        # the correction L_i = B_i^-1, B_i = sum_j V_j grad_i W_ij (x) (r_j - r_i), on the flagged rows
        l0, l1, l2, l3 = 1.0, 0.0, 0.0, 1.0
        corrected = flags[i] != 0
        if corrected:
            bxx = 0.0
            bxy = 0.0
            byx = 0.0
            byy = 0.0
            for k in range(start[i], start[i + 1]):
                j = index[k]
                dx = pos[i, 0] - pos[j, 0]
                dy = pos[i, 1] - pos[j, 1]
                r2 = dx * dx + dy * dy
                if j == i or r2 >= reach2:
                    continue
                r = math.sqrt(r2)
                g = cdw * volume[j] * pressure_slope(r * inv_h, grad_mode) / r
                bxx -= g * dx * dx
                bxy -= g * dx * dy
                byx -= g * dy * dx
                byy -= g * dy * dy
            det = bxx * byy - bxy * byx
            if det > 1e-3 * (bxx * bxx + byy * byy):
                l0 = byy / det
                l1 = -bxy / det
                l2 = -byx / det
                l3 = bxx / det
        q = indptr[a] + 1
        sx = 0.0
        sy = 0.0
        for k in range(start[i], start[i + 1]):
            j = index[k]
            if j == i:
                continue
            dx = pos[i, 0] - pos[j, 0]
            dy = pos[i, 1] - pos[j, 1]
            r2 = dx * dx + dy * dy
            if r2 >= reach2:
                continue
            r = math.sqrt(r2)
            g = cdw * volume[j] * pressure_slope(r * inv_h, grad_mode) / r
            ex = l0 * g * dx + l1 * g * dy
            ey = l2 * g * dx + l3 * g * dy
            sx += ex
            sy += ey
            if local[j] >= 0:
                indices[q] = local[j]
                if kind[j] != FLUID and not corrected:
                    nx = wall_normal[j, 0]
                    ny = wall_normal[j, 1]
                    if nx != 0.0 or ny != 0.0:
                        e = ex * nx + ey * ny
                        ex = e * nx
                        ey = e * ny
                gxs[q] = ex
                gys[q] = ey
                q += 1
        indices[indptr[a]] = local[i]
        gxs[indptr[a]] = -sx if corrected else sx
        gys[indptr[a]] = -sy if corrected else sy
    return indptr, indices, gxs, gys


@njit(cache=True, parallel=True, fastmath=PAIR_SUM)
def morris_matrix(pos, kind, volume, rho0, local, rows, start, index, hk):
    """The Morris Laplacian of the module notes times -V_i, in the symmetric (graph) form, over
    the rows given (fluid and wall) and the columns of ``gradient_matrix``: off-diagonal entries
    -w_ij, diagonal sum_j w_ij, w_ij = 2 V_i V_j |r_ij . grad_i W_ij| / ((r_ij^2 + eta^2) rho0_ij),
    rho0_ij the mean density of the pair, a wall taking its fluid partner's (so that w_ij = w_ji
    whatever the walls' material)."""
    n = rows.shape[0]
    size = np.empty(n, np.int64)
    _neighbour_counts(pos, kind, local, rows, start, index, hk, False, size)
    indptr = _row_pointers(size)
    nnz = indptr[n]
    indices = np.empty(nnz, np.int32)
    data = np.empty(nnz)
    inv_h = 1.0 / hk
    cdw = SIGMA_2D / (hk * hk * hk)
    reach2 = 4.0 * hk * hk
    eta2 = (ETA * hk) ** 2
    for a in prange(n):
        i = rows[a]
        q = indptr[a] + 1
        diag = 0.0
        for k in range(start[i], start[i + 1]):
            j = index[k]
            if j == i or local[j] < 0:
                continue
            dx = pos[i, 0] - pos[j, 0]
            dy = pos[i, 1] - pos[j, 1]
            r2 = dx * dx + dy * dy
            if r2 >= reach2:
                continue
            r = math.sqrt(r2)
            ri = rho0[i] if kind[i] == FLUID else rho0[j]
            rj = rho0[j] if kind[j] == FLUID else ri
            w = -4.0 * volume[i] * volume[j] * cdw * m4_slope(r * inv_h) * r / ((r2 + eta2) * (ri + rj))
            diag += w
            indices[q] = local[j]
            data[q] = -w
            q += 1
        indices[indptr[a]] = local[i]
        data[indptr[a]] = diag
    return indptr, indices, data


@njit(cache=True, parallel=True, fastmath=PAIR_SUM)
def wall_extrapolation(pos, kind, rho0, local, walls, start, index, hk, gx, gy):
    """Adami, Hu & Adams (2012)'s wall pressure as a linear map of the fluid's, eq. (27) with the
    wall at rest: p_w = sum_f W_wf (p_f + rho0_f g . (r_w - r_f)) / sum_f W_wf, over the fluid
    within the support of each wall row.  Returns (indptr, indices, weights, offset): the
    weights W_wf / sum W in CSR form (a row per wall row, fluid ``local`` columns) and the
    hydrostatic offset [Pa] of each row (a row with no fluid in the support is empty, p_w = 0)."""
    n = walls.shape[0]
    size = np.empty(n, np.int64)
    _neighbour_counts(pos, kind, local, walls, start, index, hk, True, size)
    indptr = _row_pointers(size - 1)
    nnz = indptr[n]
    indices = np.empty(nnz, np.int32)
    data = np.empty(nnz)
    offset = np.zeros(n)
    inv_h = 1.0 / hk
    reach2 = 4.0 * hk * hk
    for a in prange(n):
        i = walls[a]
        q = indptr[a]
        sw = 0.0
        so = 0.0
        for k in range(start[i], start[i + 1]):
            j = index[k]
            if kind[j] != FLUID or local[j] < 0:
                continue
            dx = pos[i, 0] - pos[j, 0]
            dy = pos[i, 1] - pos[j, 1]
            r2 = dx * dx + dy * dy
            if r2 >= reach2:
                continue
            w = m4_shape(math.sqrt(r2) * inv_h)
            indices[q] = local[j]
            data[q] = w
            sw += w
            so += w * rho0[j] * (gx * dx + gy * dy)
            q += 1
        if sw > 0.0:
            for e in range(indptr[a], indptr[a + 1]):
                data[e] /= sw
            offset[a] = so / sw
    return indptr, indices, data, offset


@njit(cache=True, parallel=True)
def complete_support(pos, kind, flags, rows, start, index, hk, out):
    """1 for the fluid rows with no free-surface particle within the support (their kernel
    sum is not truncated by the surface), else 0."""
    reach2 = 4.0 * hk * hk
    for a in prange(rows.shape[0]):
        i = rows[a]
        c = 1 if flags[i] == 0 else 0
        if c == 1:
            for k in range(start[i], start[i + 1]):
                j = index[k]
                if kind[j] == FLUID and flags[j] != 0:
                    dx = pos[i, 0] - pos[j, 0]
                    dy = pos[i, 1] - pos[j, 1]
                    if dx * dx + dy * dy < reach2:
                        c = 0
                        break
        out[a] = c



@njit(cache=True, parallel=True)
def flag_isolated(pos, rows, start, index, hk, flags):
    """Flag (as free surface, p = 0) the rows with no neighbour within the support: a particle
    alone in the gas has no equation to carry a pressure."""
    reach2 = 4.0 * hk * hk
    for a in prange(rows.shape[0]):
        i = rows[a]
        if flags[i] != 0:
            continue
        alone = True
        for k in range(start[i], start[i + 1]):
            j = index[k]
            dx = pos[i, 0] - pos[j, 0]
            dy = pos[i, 1] - pos[j, 1]
            if j != i and dx * dx + dy * dy < reach2:
                alone = False
                break
        if alone:
            flags[i] = 1


@njit(cache=True, parallel=True)
def nearest_fluid(pos, kind, rows, start, index, out):
    """The distance [m] from each row to its nearest fluid neighbour in the list (inf if none)."""
    for a in prange(rows.shape[0]):
        i = rows[a]
        best = np.inf
        for k in range(start[i], start[i + 1]):
            j = index[k]
            if kind[j] != FLUID or j == i:
                continue
            dx = pos[i, 0] - pos[j, 0]
            dy = pos[i, 1] - pos[j, 1]
            best = min(best, dx * dx + dy * dy)
        out[a] = math.sqrt(best)
