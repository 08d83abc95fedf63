"""SPH heat conduction: the rate of heat of each particle from its neighbours.

Two forms, both a Brookshaw (1985) second-derivative estimate
(r_ab . grad_a W_ab) / |r_ab|^2 over pairs, r_ab . grad_a W_ab = r dW/dr <= 0:

``FORM_HARMONIC`` (default; Cleary & Monaghan 1999, J. Comput. Phys. 148, 227):

    q_a = m_a dh_a/dt = sum_b  m_a m_b / (rho_a rho_b) * k_ab * (T_a - T_b) * r dW/dr / (r^2 + eta^2)
    k_ab = 4 k_a k_b / (k_a + k_b)

  k_ab is twice the harmonic mean: heat flux is continuous across a jump of
  conductivity (ice/water: 2.2 against 0.606 W/(m K)), and the pair term is
  antisymmetric in a, b, so the total heat of the particles changes only by
  what crosses the walls (exact energy bookkeeping).

``FORM_SEED`` (seed eq. 3 read literally, kept as a named option):

    dT_a/dt = sum_b m_b/rho_b * (K_a/(C_a rho_a) + K_b/(C_b rho_b)) * (T_a - T_b) * r dW/dr / (r^2 + eta^2)
    q_a = m_a C_a dT_a/dt

  It is the same operator where all properties are equal, but it averages
  diffusivities arithmetically and is not antisymmetric when rho C differs
  between a and b, so heat is not conserved at an ice/water interface.

``FORM_KIRCHHOFF`` (Kirchhoff transform of the conductivity; default):

    q_a = sum_b  m_a m_b / (rho_a rho_b) * 2 (Phi_a - Phi_b) * r dW/dr / (r^2 + eta^2),
    Phi(T) = int_{T_s}^T k(T') dT'

  With k a function of temperature through the phase (k_s below the solidus,
  k_l above, the mixture in a mushy interval), the heat flux is -grad Phi, so
  the pair term is the exact series conductance of a pair that straddles the
  front: 1D steady conduction through ice then water carries
  (k_s (T_m - T_a) + k_l (T_b - T_m)) / r, whatever the distance.  The
  harmonic mean gives such a pair the conductance of equal ice and water
  lengths, which with a kernel several spacings wide is a thermal resistance
  at the front of O(h): the front lags by about 0.4 h_k (measured, stefan
  case).  Phi is per material: a pair of two different materials falls back
  to the harmonic form.  Antisymmetric, so conservative like the harmonic one.

For equal properties all three reduce to (k/rho) Laplacian(T) (Brookshaw's factor 2
is in k_ab = 2k and in alpha_a + alpha_b = 2 alpha).  eta = 0.01 h_k.

Particles: rows with ``conducting[i] = 1`` (fluid or frozen) get a rate; wall
rows with ``wall_active[j] = 1`` take part as neighbours with the temperature
``T[j]``, conductivity ``k[j]`` and specific heat ``c[j]`` the caller gave
them (a mirror image of a particle), or, where ``k[j]`` is NaN, the
conductivity (and diffusivity) of the particle they face (a wall as a
continuation of the medium it bounds); always their own volume m/rho.  Inactive wall rows do not
conduct.  The part of q_a that comes from wall neighbours is written to
``q_fixed`` / ``q_insulated`` by the wall's kind (``wall_fixed[j]``), for the
energy bookkeeping.  Units: W m-1 (2D, per unit depth).
"""
import math

from numba import prange

from .compiled import compiled
from .kernels import SIGMA_2D, m4_slope

FORM_HARMONIC = 0
FORM_SEED = 1
FORM_KIRCHHOFF = 2
FORMS = {"kirchhoff": FORM_KIRCHHOFF, "harmonic": FORM_HARMONIC, "seed": FORM_SEED}


@compiled()
def kirchhoff(T, k_s, k_l, T_s, dT):
    """Phi(T) = int_{T_s}^T k dT' [W m-1] for k = k_s (T <= T_s), k_l (T >= T_s + dT),
    linear in between."""
    x = T - T_s
    if x <= 0.0:
        return k_s * x
    if x >= dT:
        return 0.5 * (k_s + k_l) * dT + k_l * (x - dT)
    return k_s * x + 0.5 * (k_l - k_s) * x * x / dT


@compiled(parallel=True)
def conduction_rate(pos, mass, rho, k, c, T, conducting, wall_active, wall_fixed, rows, start, index, hk, form,
                    law, phi, k_s, k_l, props, q, q_fixed, q_insulated):
    """``law[i]``: material index (-1 on a wall row without properties of its own);
    ``phi``: Phi(T) of every active row (FORM_KIRCHHOFF; NaN on wall rows without
    their own properties: computed with particle i's law); ``k_s``, ``k_l`` and
    ``props`` (enthalpy property rows: T_s in column 0, dT in column 1) define the
    law of each row.  ``rows``: the conducting rows (only they are written)."""
    inv_h = 1.0 / hk
    cdw = SIGMA_2D / (hk * hk * hk)
    eta2 = (0.01 * hk) ** 2
    for a in prange(rows.shape[0]):
        i = rows[a]
        qi = 0.0
        qf = 0.0
        qn = 0.0
        if conducting[i]:
            for s in range(start[i], start[i + 1]):
                j = index[s]
                wall = not conducting[j]
                if wall and not wall_active[j]:
                    continue
                dx = pos[i, 0] - pos[j, 0]
                dy = pos[i, 1] - pos[j, 1]
                r2 = dx * dx + dy * dy
                r = math.sqrt(r2)
                # r W'(r) / (r^2 + eta^2): zero beyond the support (and at r = 0)
                g = cdw * m4_slope(r * inv_h) * r / (r2 + eta2)
                # m_j / rho_j is the neighbour's own volume; a wall row without
                # properties of its own (NaN) takes those of particle i
                own = not (wall and math.isnan(k[j]))
                kj = k[j] if own else k[i]
                vol = mass[i] * mass[j] / (rho[i] * rho[j])
                if form == FORM_KIRCHHOFF and (law[j] == law[i] or not own):
                    phij = phi[j] if own else kirchhoff(T[j], k_s[i], k_l[i], props[i, 0], props[i, 1])
                    term = vol * 2.0 * (phi[i] - phij) * g
                elif form != FORM_SEED:
                    term = vol * (4.0 * k[i] * kj / (k[i] + kj)) * (T[i] - T[j]) * g
                else:
                    alpha_i = k[i] / (c[i] * rho[i])
                    alpha_j = kj / (c[j] * rho[j]) if own else alpha_i
                    term = mass[i] * c[i] * mass[j] / rho[j] * (alpha_i + alpha_j) * (T[i] - T[j]) * g
                qi += term
                if wall:
                    if wall_fixed[j]:
                        qf += term
                    else:
                        qn += term
        q[i] = qi
        q_fixed[i] = qf
        q_insulated[i] = qn
