"""Viscous accelerations.

Laminar term of seed eq. (2), in the form of Morris, Fox & Zhu (1997):

    a_a = sum_b m_b (mu_a + mu_b) / (rho_a rho_b) * v_ab (r_ab . grad_a W_ab) / (|r_ab|^2 + eta^2)

with v_ab = v_a - v_b, mu = rho nu and eta = 0.01 h_k (regularisation; Morris et al.
use 0.1 h, a larger guard against r -> 0 that changes nothing at lattice spacings).
Wall particles are at rest and carry the viscosity of the fluid they touch,
which gives a no-slip wall.

Artificial viscosity (Monaghan 1992), a numerical device for damping particle
noise.  Its strength alpha is the backend's option; ``isph-numba``'s default variant
has it ON (alpha = 0.02, with c = alpha_c h_k / (sqrt 2 dt), the sound speed of one
correction pass a step), which is a kinematic viscosity alpha c h_k / 8 (for compressing
pairs only), recorded in every result (``info_artificial_viscosity_m2_s`` and
``info_artificial_to_physical_viscosity``): 1.1e-4 m2/s on the dam break at a/dx = 40,
123 times water's (the collapse then runs at a Reynolds number of ~560 instead of 6e4;
247 times at 20), 41-82 times water's on the hydrostatic tank, 5 % of the oil's on the
slope, 6-9 % on the sessile drop.  It is not small where the fluid is water: with
alpha = 0 the dam-break front leads Martin & Moyce by more (RMS 9.9 % against 8.1 % at
a/dx = 20, 11.9 % against 7.4 % at 40) and the resting tank's spurious currents are 3.5
times larger (RMS 0.0088 against 0.0025 sqrt(gH) at 20), while the pressure is unchanged.
``wcsph-numba`` has none (it records 0).

    a_a += - sum_b m_b Pi_ab grad_a W_ab,
    Pi_ab = - alpha c mu_ab / rho_ab,  mu_ab = h_k v_ab.r_ab / (|r_ab|^2 + eta^2)  if v_ab.r_ab < 0, else 0
"""
import math

from numba import prange

from ..interface import FLUID
from .compiled import compiled
from .kernels import PAIR_SUM, SIGMA_2D, m4_slope


@compiled(parallel=True, fastmath=PAIR_SUM)
def viscous_acceleration(pos, vel, mass, rho, mu, kind, rows, start, index, hk, av_alpha, av_c, acc):
    """Writes the viscous (+ artificial) acceleration of the rows given (the fluid rows) into ``acc``.

    Written for speed (the formula above, arranged):
    G = W'(r)/r and 1/(r^2 + eta^2) are formed once per pair, and the artificial term
    is branch-free (min(v_ab.r_ab, 0)), which halved its cost against a branch taken
    by half the pairs."""
    inv_h = 1.0 / hk
    cdw = SIGMA_2D / (hk * hk * hk)
    eta2 = (0.01 * hk) ** 2
    art = av_alpha > 0.0
    avk = av_alpha * av_c * hk
    for a in prange(rows.shape[0]):
        i = rows[a]
        xi = pos[i, 0]
        yi = pos[i, 1]
        ui = vel[i, 0]
        vi = vel[i, 1]
        mui = mu[i]
        rhoi = rho[i]
        ax = 0.0
        ay = 0.0
        for k in range(start[i], start[i + 1]):     # branch-free (see ``density``)
            j = index[k]
            dx = xi - pos[j, 0]
            dy = yi - pos[j, 1]
            r2 = dx * dx + dy * dy
            r = math.sqrt(r2)
            g = cdw * m4_slope(r * inv_h) * (1.0 / r if r > 0.0 else 0.0)     # W'(r) / r (0 beyond 2 h_k)
            # walls are at rest and take the viscosity of the fluid they touch; the loads are
            # unconditional and only their use is selected, which lets the loop vectorise
            fluid_j = kind[j] == FLUID
            uj = vel[j, 0]
            vj = vel[j, 1]
            muj = mu[j]
            dvx = ui - (uj if fluid_j else 0.0)
            dvy = vi - (vj if fluid_j else 0.0)
            muj = muj if fluid_j else mui
            rhoj = rho[j]
            inv_r2e = 1.0 / (r2 + eta2)
            # m_b (mu_a + mu_b)/(rho_a rho_b) (r_ab . grad W) / (r^2 + eta^2), r_ab . grad W = r^2 G
            f = mass[j] * (mui + muj) / (rhoi * rhoj) * r2 * inv_r2e * g
            ax += f * dvx
            ay += f * dvy
            if art:
                # -m_b Pi_ab G r_ab, Pi_ab = -alpha c h_k min(v_ab.r_ab, 0) / (r^2 + eta^2) / rho_ab
                vr = min(dvx * dx + dvy * dy, 0.0)
                h = mass[j] * g * (avk * vr * inv_r2e) * (2.0 / (rhoi + rhoj))
                ax += h * dx
                ay += h * dy
        acc[i, 0] = ax
        acc[i, 1] = ay
