"""Viscous accelerations.

Laminar term of seed eq. (2), in the form of Morris, Fox & Zhu (1997):

    a_a = sum_b m_b (mu_a + mu_b) / (rho_a rho_b) * v_ab (r_ab . grad_a W_ab) / (|r_ab|^2 + eta^2)

with v_ab = v_a - v_b, mu = rho nu and eta = 0.01 h_k (regularisation; Morris et al.
use 0.1 h, a larger guard against r -> 0 that changes nothing at lattice spacings).
Wall particles are at rest and carry the viscosity of the fluid they touch,
which gives a no-slip wall.

Optional artificial viscosity (Monaghan 1992), a numerical device for
damping particle noise, off unless a case asks for it:

    a_a += - sum_b m_b Pi_ab grad_a W_ab,
    Pi_ab = - alpha c mu_ab / rho_ab,  mu_ab = h_k v_ab.r_ab / (|r_ab|^2 + eta^2)  if v_ab.r_ab < 0, else 0
"""
import math

from numba import njit, prange

from ..interface import FLUID
from .kernels import dw_m4


@njit(cache=True)
def morris_pair(m_j, mu_i, mu_j, rho_i, rho_j, r, r2, dwdr, eta2):
    """The pair coefficient f with a_a += f v_ab:  m_b (mu_a + mu_b)/(rho_a rho_b) r W'(r) / (r^2 + eta^2)."""
    return m_j * (mu_i + mu_j) / (rho_i * rho_j) * (r * dwdr) / (r2 + eta2)


@njit(cache=True, parallel=True)
def viscous_acceleration(pos, vel, mass, rho, mu, kind, start, index, hk, av_alpha, av_c, acc):
    """Writes the viscous (+ artificial) acceleration of fluid rows into ``acc``."""
    n = pos.shape[0]
    support = 2.0 * hk
    eta2 = (0.01 * hk) ** 2
    for i in prange(n):
        ax = 0.0
        ay = 0.0
        if kind[i] == FLUID:
            for k in range(start[i], start[i + 1]):
                j = index[k]
                dx = pos[i, 0] - pos[j, 0]
                dy = pos[i, 1] - pos[j, 1]
                r2 = dx * dx + dy * dy
                r = math.sqrt(r2)
                if r >= support or r == 0.0:
                    continue
                dwdr = dw_m4(r, hk)
                uj = vel[j, 0] if kind[j] == FLUID else 0.0
                vj = vel[j, 1] if kind[j] == FLUID else 0.0
                dvx = vel[i, 0] - uj
                dvy = vel[i, 1] - vj
                muj = mu[j] if kind[j] == FLUID else mu[i]
                # r_ab . grad_a W = r dW/dr
                f = morris_pair(mass[j], mu[i], muj, rho[i], rho[j], r, r2, dwdr, eta2)
                ax += f * dvx
                ay += f * dvy
                if av_alpha > 0.0:
                    vr = dvx * dx + dvy * dy
                    if vr < 0.0:
                        muab = hk * vr / (r2 + eta2)
                        pi_ab = -av_alpha * av_c * muab / (0.5 * (rho[i] + rho[j]))
                        g = -mass[j] * pi_ab * dwdr / r
                        ax += g * dx
                        ay += g * dy
        acc[i, 0] = ax
        acc[i, 1] = ay
