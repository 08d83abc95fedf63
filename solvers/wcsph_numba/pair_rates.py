"""One neighbour pass for every pair term of weakly compressible SPH: the
pressure and viscous accelerations and the density rate (continuity plus
delta-SPH diffusion).

The terms are those of ``sphbench.solvers.common`` (``pressure_gradient``,
``viscosity``, ``continuity.continuity_pair``, ``density_diffusion.diffusion_pair``),
the same arithmetic as the one-term loops there (``pressure_acceleration``, ``viscous_acceleration``, ``continuity_rate``,
``add_density_diffusion``); doing them in one pass reads each neighbour and
evaluates r and the kernel gradient once instead of four times
(tests/test_wcsph.py checks the two agree).
"""
import math

from numba import prange

from ..common.compiled import compiled
from ..common.kernels import PAIR_SUM, SIGMA_2D, m4_slope, pressure_slope
from ..interface import FLUID


@compiled(parallel=True, fastmath=PAIR_SUM)
def pair_rates(pos, vel, mass, kind, p_over_rho2, rho, mu, rows, start, index, hk, grad_mode, pressure_scale,
               viscous, diffusion_coef, grad, use_gradient, acc, drho):
    """acc (N, 2) = ``pressure_scale`` x pressure + viscous acceleration and drho (N,) =
    continuity + diffusion (``diffusion_coef`` = delta h_k c0; 0 = none) of the rows given
    (the fluid rows); walls at rest.  ``p_over_rho2``: p / rho^2 of every particle."""
    inv_h = 1.0 / hk
    cdw = SIGMA_2D / (hk * hk * hk)
    eta2 = (0.01 * hk) ** 2
    # every term is computed for every listed pair (no branch in the loop, which then
    # vectorises); a term that is off is multiplied by zero
    visc = 1.0 if viscous else 0.0
    gmul = 1.0 if use_gradient else 0.0
    for a in prange(rows.shape[0]):
        i = rows[a]
        xi = pos[i, 0]
        yi = pos[i, 1]
        ui = vel[i, 0]
        vi = vel[i, 1]
        rhoi = rho[i]
        pi = p_over_rho2[i]
        mui = mu[i]
        gix = grad[i, 0]
        giy = grad[i, 1]
        ax = 0.0
        ay = 0.0
        vx = 0.0
        vy = 0.0
        dr = 0.0
        dd = 0.0
        for k in range(start[i], start[i + 1]):     # branch-free (see ``common.density``)
            j = index[k]
            dx = xi - pos[j, 0]
            dy = yi - pos[j, 1]
            r2 = dx * dx + dy * dy
            r = math.sqrt(r2)
            inv_r = 1.0 / r if r > 0.0 else 0.0
            q = r * inv_h
            fluid_j = kind[j] == FLUID
            g = cdw * m4_slope(q) * inv_r          # W'(r) / r, 0 beyond the support
            gp = cdw * pressure_slope(q, grad_mode) * inv_r
            rhoj = rho[j]
            mj = mass[j]
            f = -mj * (pi + p_over_rho2[j]) * gp
            ax += f * dx
            ay += f * dy
            uj = vel[j, 0]               # unconditional loads, selected uses
            vj = vel[j, 1]
            muj = mu[j]
            dvx = ui - (uj if fluid_j else 0.0)
            dvy = vi - (vj if fluid_j else 0.0)
            h = mj * (mui + (muj if fluid_j else mui)) / (rhoi * rhoj) * r2 * g / (r2 + eta2)
            vx += h * dvx
            vy += h * dvy
            dr += mj * g * (dvx * dx + dvy * dy)
            # psi_ab . grad_a W_ab V_b, psi_ab . r_ab = -2 (rho_b - rho_a) - (<grad rho>_a + <grad rho>_b) . r_ab,
            # fluid neighbours only
            gjx = grad[j, 0]
            gjy = grad[j, 1]
            psi_r = -2.0 * (rhoj - rhoi) - gmul * ((gix + gjx) * dx + (giy + gjy) * dy)
            e = psi_r * mj / rhoj * g
            dd += e if fluid_j else 0.0
        acc[i, 0] = pressure_scale * ax + visc * vx
        acc[i, 1] = pressure_scale * ay + visc * vy
        drho[i] = dr + diffusion_coef * dd
