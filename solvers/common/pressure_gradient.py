"""The symmetric SPH pressure acceleration, seed eqs. (2) and (6):

    a_a = - sum_b m_b (p_a / rho_a^2 + p_b / rho_b^2) grad_a W_ab     [m s^-2]

Pairwise antisymmetric, so it conserves linear momentum exactly between fluid
particles.  Wall particles take part as neighbours (with the pressure the
caller gives them) but are never accelerated: only the rows given (the fluid
rows) are written.
"""
import math

from numba import prange

from .compiled import compiled
from .kernels import PAIR_SUM, SIGMA_2D, dw_m4, dw_m4_tc, lattice_kernel_sum, pressure_slope


@compiled()
def kernel_gradient(r, hk, grad_mode):
    return dw_m4_tc(r, hk) if grad_mode == 1 else dw_m4(r, hk)


@compiled(parallel=True, fastmath=PAIR_SUM)
def pressure_acceleration(pos, mass, p_over_rho2, rows, start, index, hk, grad_mode, acc):
    """The acceleration of the rows given (the fluid rows) from ``p_over_rho2`` = p / rho^2
    of every particle (fluid and wall neighbours) [m^5 kg^-1 s^-2] (the caller forms it once
    per pass: no division by rho_b^2 per pair).  ``grad_mode`` 0: the M4 kernel gradient;
    1: the Thomas-Couchman gradient (``kernels.tc_slope``), which has no pairing instability
    under compression at h_k = 2d."""
    inv_h = 1.0 / hk
    cdw = SIGMA_2D / (hk * hk * hk)
    for a in prange(rows.shape[0]):
        i = rows[a]
        xi = pos[i, 0]
        yi = pos[i, 1]
        pi = p_over_rho2[i]
        ax = 0.0
        ay = 0.0
        for k in range(start[i], start[i + 1]):     # branch-free (see ``density``)
            j = index[k]
            dx = xi - pos[j, 0]
            dy = yi - pos[j, 1]
            r = math.sqrt(dx * dx + dy * dy)
            inv_r = 1.0 / r if r > 0.0 else 0.0     # a coincident pair: r_ab = 0, no force
            f = -mass[j] * (pi + p_over_rho2[j]) * pressure_slope(r * inv_h, grad_mode) * inv_r
            ax += f * dx
            ay += f * dy
        acc[i, 0] = cdw * ax
        acc[i, 1] = cdw * ay


@compiled(parallel=True)
def pressure_over_density2(p, rho, rows, out):
    """out = p / rho^2 on the rows given."""
    for a in prange(rows.shape[0]):
        i = rows[a]
        out[i] = p[i] / (rho[i] * rho[i])


@compiled()
def lattice_gradient_moment(spacing, hk, grad_mode):
    """M = -sum_b V_b x_ab^2 W'(r_ab) / r_ab over an infinite square lattice of spacing d,
    V_b = d^2 / (the lattice kernel sum), i.e. the factor by which the SPH gradient of a
    linear field differs from the exact one on the initial lattice (1 in the continuum).

    At h_k = 2d: 0.9991 for M4, 0.9922 for Thomas-Couchman (whose normalisation TC_NORM
    is the continuum's).  A backend may divide its pressure force by M so that a
    hydrostatic pressure gradient is balanced exactly on the lattice."""
    n = int(math.ceil(2.0 * hk / spacing)) + 1
    total = 0.0
    for i in range(-n, n + 1):
        for j in range(-n, n + 1):
            r = spacing * math.sqrt(i * i + j * j)
            if r > 0.0 and r < 2.0 * hk:
                total += (i * spacing) ** 2 * kernel_gradient(r, hk, grad_mode) / r
    return -spacing * spacing * total / lattice_kernel_sum(spacing, hk)
