"""The M4 cubic B-spline kernel in 2D (Monaghan & Lattanzio 1985), seed eq. (1).

    W(r, h_k) = sigma / h_k^2 * { 1 - 3/2 q^2 + 3/4 q^3   0 <= q < 1
                                { 1/4 (2 - q)^3           1 <= q < 2
                                { 0                       q >= 2
    q = r / h_k,  sigma = 10 / (7 pi)                      [W] = m^-2

``h_k`` is the *kernel scale*: the support radius is ``2 h_k``.  The seed sets
the smoothing length h = 2 particle diameters but does not say whether the
support is h or 2h, so the case chooses (``numerics.kernel_support``):

* ``"2h"``: h_k = h, support radius 2h (about 50 neighbours at h = 2d);
* ``"h"``:  h_k = h / 2, support radius h (about 12 neighbours at h = 2d).

:func:`kernel_scale` turns (h, convention) into h_k; everything downstream
uses h_k only.
"""
import math

import numpy as np

from .compiled import compiled

SIGMA_2D = 10.0 / (7.0 * math.pi)
SUPPORT_CONVENTIONS = ("2h", "h")

#: numba ``fastmath`` flags of the pair loops of ``common``: only ``reassoc``, which lets
#: LLVM vectorise the sum over a particle's neighbours (four pairs at a time with AVX2).
#: The sum is then taken in another order than the list's: the result differs at the
#: rounding level (1e-16 relative), is the same from run to run and at any thread count
#: (each particle's sum is one thread's), and may differ on a CPU with wider vectors.  The
#: helpers a pair loop calls (``m4_slope``, ...) state their own ``fastmath`` (off), so the
#: flag does not spread to them (``common.compiled``).  No
#: other liberty is taken (no ``nnan``/``ninf``: a blow-up's NaN still propagates and is
#: caught).  Measured on this 2-core machine (hydrostatic tank at 40 after 2 s, per listed
#: pair and thread): summation 4.2 -> 2.9 ns, pressure force 8.2 -> 3.7 ns.
PAIR_SUM = {"reassoc"}


def kernel_scale(h: float, support: str) -> float:
    """Kernel scale h_k [m] such that the support radius is 2 h_k."""
    if support == "2h":
        return h
    if support == "h":
        return 0.5 * h
    raise ValueError(f"kernel support must be one of {SUPPORT_CONVENTIONS}, got {support!r}")


# The kernel as a function of q = r / h_k, without its normalisation, written
# without branches: max(2 - q, 0)^3 / 4 - max(1 - q, 0)^3 is the same polynomial
# as the piecewise form above on each piece (expand it), and branch-free code is
# what the pair loops want (the pieces of a neighbour's q are not predictable).
# The pair loops take q = r * (1 / h_k) and the normalisations once per call.

@compiled()
def m4_shape(q):
    """W(r) h_k^2 / sigma  (dimensionless)."""
    a = max(2.0 - q, 0.0)
    b = max(1.0 - q, 0.0)
    return 0.25 * a * a * a - b * b * b


@compiled()
def m4_slope(q):
    """dW/dr h_k^3 / sigma  (dimensionless, <= 0)."""
    a = max(2.0 - q, 0.0)
    b = max(1.0 - q, 0.0)
    return 3.0 * b * b - 0.75 * a * a


@compiled()
def w_m4(r, hk):
    """Kernel value W(r) [m^-2]."""
    return SIGMA_2D / (hk * hk) * m4_shape(r / hk)


@compiled()
def dw_m4(r, hk):
    """Radial derivative dW/dr [m^-3] (<= 0).  grad_a W_ab = dW/dr * r_ab / |r_ab|."""
    return SIGMA_2D / (hk * hk * hk) * m4_slope(r / hk)


# Thomas & Couchman (1992) gradient: |dW/dr| held at its maximum (q = 2/3) inside
# q < 2/3.  The M4 gradient magnitude falls to 0 as q -> 0, so for h_k = 2d the
# nearest neighbours (q = 1/2) sit where W'' < 0, which is where a compressive
# stress is unstable (Swegle et al. 1995): rows of particles pair up under
# hydrostatic pressure.  The modified gradient is monotone, which removes that.
# Its continuum second moment -1/2 int r W' dA is TC_NORM instead of 1:
#   1 + pi sigma int_0^{2/3} q^2 (1 - 3/2 q)^2 dq = 1 + (10/7)(4/405)
# dw_m4_tc divides by it, so that it reproduces a linear pressure field.
TC_NORM = 1.0 + (10.0 / 7.0) * (4.0 / 405.0)
_INV_TC_NORM = 1.0 / TC_NORM


@compiled()
def tc_slope(q):
    """The Thomas-Couchman dW/dr h_k^3 / sigma, normalised by TC_NORM (m4_slope(2/3) = -1)."""
    return (m4_slope(q) if q >= 2.0 / 3.0 else -1.0) * _INV_TC_NORM


@compiled()
def dw_m4_tc(r, hk):
    """Thomas-Couchman radial derivative [m^-3], normalised by TC_NORM (<= 0)."""
    return SIGMA_2D / (hk * hk * hk) * tc_slope(r / hk)


@compiled()
def pressure_slope(q, grad_mode):
    """The kernel slope of a pressure force: 0 = M4, 1 = Thomas-Couchman."""
    return tc_slope(q) if grad_mode == 1 else m4_slope(q)


@compiled()
def lattice_kernel_sum(spacing, hk):
    """sum_b d^2 W(r_ab) over an infinite square lattice of spacing d, self included.

    Used to give particles the mass that makes an unperturbed interior lattice
    sit exactly at the reference density (m = rho0 d^2 / this sum).
    """
    n = int(math.ceil(2.0 * hk / spacing)) + 1
    total = 0.0
    for i in range(-n, n + 1):
        for j in range(-n, n + 1):
            r = spacing * math.sqrt(i * i + j * j)
            total += spacing * spacing * w_m4(r, hk)
    return total


def w_array(r: np.ndarray, hk: float) -> np.ndarray:
    """Vectorised kernel value, for tests and post-processing."""
    return np.array([w_m4(float(x), hk) for x in np.ravel(r)]).reshape(np.shape(r))


def dw_array(r: np.ndarray, hk: float) -> np.ndarray:
    """Vectorised dW/dr, for tests and post-processing."""
    return np.array([dw_m4(float(x), hk) for x in np.ravel(r)]).reshape(np.shape(r))
