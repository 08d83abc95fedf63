"""One neighbour pass for every pair term of weakly compressible SPH: the
pressure and viscous accelerations and the density rate (continuity plus
delta-SPH diffusion).

The terms are the pair functions of ``sphbench.solvers.common``
(``pressure_gradient.pressure_pair``, ``viscosity.morris_pair``,
``continuity.continuity_pair``, ``density_diffusion.diffusion_pair``), the same
arithmetic as the one-term loops there (``pressure_acceleration``,
``viscous_acceleration``, ``continuity_rate``, ``add_density_diffusion``); doing
them in one pass reads each neighbour and evaluates r and the kernel gradient
once instead of four times (tests/test_wcsph.py checks the two agree).
"""
import math

from numba import njit, prange

from ..common.continuity import continuity_pair
from ..common.density_diffusion import diffusion_pair
from ..common.kernels import dw_m4
from ..common.pressure_gradient import kernel_gradient, pressure_pair
from ..common.viscosity import morris_pair
from ..interface import FLUID


@njit(cache=True, parallel=True)
def pair_rates(pos, vel, mass, kind, p, rho, mu, start, index, hk, grad_mode, pressure_scale, viscous,
               diffusion_coef, grad, use_gradient, acc, drho):
    """acc (N, 2) = ``pressure_scale`` x pressure + viscous acceleration and drho (N,) =
    continuity + diffusion (``diffusion_coef`` = delta h_k c0; 0 = none) of fluid rows;
    walls at rest."""
    n = pos.shape[0]
    support = 2.0 * hk
    eta2 = (0.01 * hk) ** 2
    for i in prange(n):
        ax = 0.0
        ay = 0.0
        vx = 0.0
        vy = 0.0
        dr = 0.0
        dd = 0.0
        if kind[i] == FLUID:
            pi = p[i] / (rho[i] * rho[i])
            for k in range(start[i], start[i + 1]):
                j = index[k]
                dx = pos[i, 0] - pos[j, 0]
                dy = pos[i, 1] - pos[j, 1]
                r2 = dx * dx + dy * dy
                r = math.sqrt(r2)
                if r >= support or r == 0.0:
                    continue
                fluid_j = kind[j] == FLUID
                dwdr = dw_m4(r, hk)
                dwp = dwdr if grad_mode == 0 else kernel_gradient(r, hk, grad_mode)
                f = pressure_pair(mass[j], pi, p[j], rho[j], dwp, r)
                ax += f * dx
                ay += f * dy
                dvx = vel[i, 0] - (vel[j, 0] if fluid_j else 0.0)
                dvy = vel[i, 1] - (vel[j, 1] if fluid_j else 0.0)
                if viscous:
                    g = morris_pair(mass[j], mu[i], mu[j] if fluid_j else mu[i], rho[i], rho[j], r, r2, dwdr, eta2)
                    vx += g * dvx
                    vy += g * dvy
                dr += continuity_pair(mass[j], dwdr, r, dvx, dvy, dx, dy)
                if diffusion_coef > 0.0 and fluid_j:
                    dd += diffusion_pair(mass[j], rho[i], rho[j], dwdr, r, dx, dy,
                                         grad[i, 0] + grad[j, 0], grad[i, 1] + grad[j, 1], use_gradient)
        acc[i, 0] = pressure_scale * ax + vx
        acc[i, 1] = pressure_scale * ay + vy
        drho[i] = dr + diffusion_coef * dd
