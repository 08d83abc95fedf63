"""Enthalpy formulation of solidification: enthalpy is the state, temperature
and liquid fraction follow from it.

Specific enthalpy h [J kg-1] of a particle, zero at the solidus T_s:

    h(T) = c_s (T - T_s)                         T <= T_s        (solid)
    h(T) = (L / dT + c_m) (T - T_s)              T_s < T < T_l   (mushy, only if dT > 0)
    h(T) = h_l + c_l (T - T_l)                   T >= T_l        (liquid)

with T_s = T_m - dT/2, T_l = T_m + dT/2 (dT the mushy interval, a case
parameter; dT = 0 is the isothermal plateau of a pure substance), c_m =
(c_s + c_l)/2 and h_l = L + c_m dT.  The liquid fraction is

    f = 0 (h <= 0),  f = h / h_l (0 < h < h_l),  f = 1 (h >= h_l),

i.e. linear in h across the plateau (for dT = 0 it is the fraction of the
latent heat taken up).  T(h) inverts h(T) piece by piece; it is continuous
and monotone, and flat (T = T_m) across the plateau when dT = 0.

The properties come per particle in a (N, 5) float array ``props`` with
columns T_s, dT, c_s, c_l, L (see :func:`pack_properties`); a particle that
does not solidify has L = 0 and c_s = c_l.
"""
import numpy as np
from numba import prange

from .compiled import compiled

T_SOLIDUS, MUSHY, C_SOLID, C_LIQUID, LATENT = range(5)


def pack_properties(freezing_point, mushy_interval, c_solid, c_liquid, latent_heat):
    """Per-particle property rows (arrays or scalars broadcast to a common length)."""
    T_m, dT, c_s, c_l, L = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in
                                                 (freezing_point, mushy_interval, c_solid, c_liquid, latent_heat)))
    if np.any(dT < 0) or np.any(L < 0) or np.any(c_s <= 0) or np.any(c_l <= 0):
        raise ValueError("enthalpy properties need dT >= 0, L >= 0, c_s > 0, c_l > 0")
    out = np.empty((T_m.size, 5))
    out[:, T_SOLIDUS] = (T_m - 0.5 * dT).ravel()
    out[:, MUSHY] = dT.ravel()
    out[:, C_SOLID] = c_s.ravel()
    out[:, C_LIQUID] = c_l.ravel()
    out[:, LATENT] = L.ravel()
    return out


@compiled()
def enthalpy_of(T, p):
    """h(T) [J kg-1] for one particle's property row ``p``."""
    Ts, dT, cs, cl, L = p[0], p[1], p[2], p[3], p[4]
    if T <= Ts:
        return cs * (T - Ts)
    cm = 0.5 * (cs + cl)
    hl = L + cm * dT
    Tl = Ts + dT
    if T >= Tl:
        return hl + cl * (T - Tl)
    return (L / dT + cm) * (T - Ts)          # dT > 0 here (T_s < T < T_l)


@compiled()
def temperature_of(h, p):
    """T(h) [K], the inverse of :func:`enthalpy_of` (T_m on the plateau when dT = 0)."""
    Ts, dT, cs, cl, L = p[0], p[1], p[2], p[3], p[4]
    if h <= 0.0:
        return Ts + h / cs
    cm = 0.5 * (cs + cl)
    hl = L + cm * dT
    if h >= hl:
        return Ts + dT + (h - hl) / cl
    if dT > 0.0:
        return Ts + h / (L / dT + cm)
    return Ts


@compiled()
def liquid_fraction_of(h, p):
    """Liquid fraction f in [0, 1]."""
    hl = p[4] + 0.5 * (p[2] + p[3]) * p[1]
    if h <= 0.0:
        return 0.0
    if h >= hl:
        return 1.0
    return h / hl


@compiled(parallel=True)
def update_state(h, props, conducting, T, f):
    """T and f of every conducting particle from its enthalpy (others untouched)."""
    for i in prange(h.shape[0]):
        if conducting[i]:
            T[i] = temperature_of(h[i], props[i])
            f[i] = liquid_fraction_of(h[i], props[i])


@compiled()
def enthalpies(T, props):
    """h(T) of every particle."""
    out = np.empty(T.shape[0])
    for i in range(T.shape[0]):
        out[i] = enthalpy_of(T[i], props[i])
    return out
