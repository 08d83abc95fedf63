"""The symmetric SPH pressure acceleration, seed eqs. (2) and (6):

    a_a = - sum_b m_b (p_a / rho_a^2 + p_b / rho_b^2) grad_a W_ab     [m s^-2]

Pairwise antisymmetric, so it conserves linear momentum exactly between fluid
particles.  Wall particles take part as neighbours (with the pressure the
caller gives them) but are never accelerated.
"""
import math

from numba import njit, prange

from ..interface import FLUID
from .kernels import dw_m4, dw_m4_tc, lattice_kernel_sum


@njit(cache=True)
def pressure_pair(m_j, pi_over_rho2, p_j, rho_j, dwdr, r):
    """The pair coefficient f with a_a += f r_ab:  -m_b (p_a/rho_a^2 + p_b/rho_b^2) W'(r) / r."""
    return -m_j * (pi_over_rho2 + p_j / (rho_j * rho_j)) * dwdr / r


@njit(cache=True)
def kernel_gradient(r, hk, grad_mode):
    return dw_m4_tc(r, hk) if grad_mode == 1 else dw_m4(r, hk)


@njit(cache=True, parallel=True)
def pressure_acceleration(pos, mass, kind, p, rho, start, index, hk, grad_mode, acc):
    """``grad_mode`` 0: the M4 kernel gradient; 1: the Thomas-Couchman gradient
    (``kernels.dw_m4_tc``), which has no pairing instability under compression at h_k = 2d."""
    n = pos.shape[0]
    support = 2.0 * hk
    for i in prange(n):
        ax = 0.0
        ay = 0.0
        if kind[i] == FLUID:
            pi = p[i] / (rho[i] * rho[i])
            for k in range(start[i], start[i + 1]):
                j = index[k]
                dx = pos[i, 0] - pos[j, 0]
                dy = pos[i, 1] - pos[j, 1]
                r = math.sqrt(dx * dx + dy * dy)
                if r < support and r > 0.0:
                    f = pressure_pair(mass[j], pi, p[j], rho[j], kernel_gradient(r, hk, grad_mode), r)
                    ax += f * dx
                    ay += f * dy
        acc[i, 0] = ax
        acc[i, 1] = ay


@njit(cache=True)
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
