"""A 2D (cylindrical) liquid drop: Young-Laplace pressure jump and the
capillary oscillation of its mode n.

* Young-Laplace (Young 1805; Laplace 1806): a drop of radius R at rest holds an
  interior pressure above the outside of  dp = gamma / R  in 2D (one principal
  curvature; gamma / R1 + gamma / R2 with R2 -> infinity for a cylinder).
* Capillary oscillation of mode n of an inviscid 2D drop (Rayleigh 1879, "On the
  capillary phenomena of jets", Proc. R. Soc. Lond. 29, 71-97; Lamb,
  Hydrodynamics, 6th ed., section 275): r = R + eps cos(n theta) cos(omega t),
  omega^2 = n (n^2 - 1) gamma / (rho R^3); for n = 2, omega^2 = 6 gamma / (rho R^3).
  The period of the aspect-ratio signal (I_xx - I_yy) is 2 pi / omega.
* Viscous damping, weak-damping estimate for irrotational motion (the
  dissipation method of Lamb, section 348, applied in 2D): amplitude ~ exp(-beta t),
  beta = 2 n (n - 1) nu / R^2  (= 4 nu / R^2 for n = 2); the damped angular
  frequency is sqrt(omega^2 - beta^2).  Valid for beta << omega.
"""
from __future__ import annotations

import math


def pressure_jump(gamma: float, radius: float) -> float:
    """Young-Laplace interior pressure of a 2D drop [Pa]."""
    return gamma / radius


def mode_frequency(gamma: float, rho: float, radius: float, n: int = 2) -> float:
    """Inviscid angular frequency of capillary mode n of a 2D drop [rad/s]."""
    return math.sqrt(n * (n * n - 1) * gamma / (rho * radius ** 3))


def damping_rate(nu: float, radius: float, n: int = 2) -> float:
    """Weak-damping amplitude decay rate of mode n [1/s]."""
    return 2.0 * n * (n - 1) * nu / radius ** 2


def damped_period(gamma: float, rho: float, nu: float, radius: float, n: int = 2) -> float:
    """Period [s] of the damped mode (2 pi / sqrt(omega^2 - beta^2))."""
    w = mode_frequency(gamma, rho, radius, n)
    b = damping_rate(nu, radius, n)
    if b >= w:
        return float("inf")
    return 2.0 * math.pi / math.sqrt(w * w - b * b)
