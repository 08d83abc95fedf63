"""delta-SPH density diffusion: a numerical diffusion of the continuity density
that removes the high-frequency pressure noise of weakly compressible SPH.

Antuono, Colagrossi, Marrone & Molteni (2010), Comput. Phys. Commun. 181,
532-549, eqs. (5)-(6) ("delta-SPH"):

    D_a = delta h c0 sum_b psi_ab . grad_a W_ab V_b,       V_b = m_b / rho_b
    psi_ab = 2 (rho_b - rho_a) (r_b - r_a) / |r_ab|^2 - (<grad rho>^L_a + <grad rho>^L_b)

with the renormalised density gradient

    <grad rho>^L_a = sum_b (rho_b - rho_a) L_a grad_a W_ab V_b,
    L_a = [ sum_b (r_b - r_a) (x) grad_a W_ab V_b ]^-1.

The gradient term makes psi vanish for a linear density field, so the
diffusion leaves a hydrostatic column alone, also where the kernel is
truncated (free surface, walls); Molteni & Colagrossi (2009)'s original form
is the same without it (``use_gradient = False``), which under gravity
diffuses the hydrostatic density gradient itself and makes a resting column
sag.  ``delta`` = 0.1 is the usual value.

Sums run over fluid neighbours only (walls are left out of the diffusion, as
Antuono et al. do for solid boundaries: the renormalisation keeps the
gradient exact where the fluid kernel is truncated by a wall).  Where L_a is
near-singular (a particle with almost no neighbours) the gradient is taken as
zero.  ``h`` here is the kernel scale h_k.
"""
import math

from numba import prange

from ..interface import FLUID
from .compiled import compiled
from .kernels import PAIR_SUM, SIGMA_2D, dw_m4, m4_slope


@compiled(parallel=True, fastmath=PAIR_SUM)
def renormalised_density_gradient(pos, mass, rho, kind, rows, start, index, hk, grad):
    """<grad rho>^L [kg m^-4] of the rows given (the fluid rows) into ``grad`` (N, 2)."""
    inv_h = 1.0 / hk
    cdw = SIGMA_2D / (hk * hk * hk)
    for a in prange(rows.shape[0]):
        i = rows[a]
        xi = pos[i, 0]
        yi = pos[i, 1]
        rhoi = rho[i]
        gx = 0.0
        gy = 0.0
        mxx = 0.0
        mxy = 0.0
        myy = 0.0
        for k in range(start[i], start[i + 1]):     # branch-free (see ``density``)
            j = index[k]
            dx = xi - pos[j, 0]
            dy = yi - pos[j, 1]
            r = math.sqrt(dx * dx + dy * dy)
            rhoj = rho[j]
            # grad_a W_ab V_b = f r_ab; fluid neighbours only; 0 beyond the support
            f = mass[j] / rhoj * cdw * m4_slope(r * inv_h) * (1.0 / r if r > 0.0 else 0.0)
            f = f if kind[j] == FLUID else 0.0
            # (r_b - r_a) (x) grad_a W_ab V_b = -f r_ab (x) r_ab (symmetric)
            mxx -= f * dx * dx
            mxy -= f * dx * dy
            myy -= f * dy * dy
            drho = rhoj - rhoi
            gx += drho * f * dx
            gy += drho * f * dy
        det = mxx * myy - mxy * mxy
        scale = 0.5 * (mxx + myy)
        if abs(det) > 1e-3 * scale * scale:
            lx = (myy * gx - mxy * gy) / det
            ly = (-mxy * gx + mxx * gy) / det
            gx = lx
            gy = ly
        else:
            gx = 0.0
            gy = 0.0
        grad[i, 0] = gx
        grad[i, 1] = gy


@compiled()
def diffusion_pair(m_j, rho_i, rho_j, dwdr, r, dx, dy, gx, gy, use_gradient):
    """psi_ab . grad_a W_ab V_b (without the factor delta h c0); (gx, gy) = <grad rho>^L_a + <grad rho>^L_b."""
    f = m_j / rho_j * dwdr / r                # grad_a W_ab V_b = f r_ab
    psi_r = -2.0 * (rho_j - rho_i)            # psi_ab . r_ab, with r_b - r_a = -r_ab
    if use_gradient:
        psi_r -= gx * dx + gy * dy
    return psi_r * f


@compiled(parallel=True, fastmath=PAIR_SUM)
def add_density_diffusion(pos, mass, rho, kind, rows, start, index, hk, delta, c0, grad, use_gradient, drho):
    """Adds D_a [kg m^-3 s^-1] to the rows given (the fluid rows) of ``drho``.  ``grad`` is read
    only when ``use_gradient`` (Antuono et al. 2010); otherwise Molteni & Colagrossi (2009)."""
    support = 2.0 * hk
    coef = delta * hk * c0
    for a in prange(rows.shape[0]):
        i = rows[a]
        s = 0.0
        for k in range(start[i], start[i + 1]):
            j = index[k]
            if kind[j] != FLUID:
                continue
            dx = pos[i, 0] - pos[j, 0]
            dy = pos[i, 1] - pos[j, 1]
            r = math.sqrt(dx * dx + dy * dy)
            if r < support and r > 0.0:
                s += diffusion_pair(mass[j], rho[i], rho[j], dw_m4(r, hk), r, dx, dy,
                                    grad[i, 0] + grad[j, 0], grad[i, 1] + grad[j, 1], use_gradient)
        drho[i] += coef * s
