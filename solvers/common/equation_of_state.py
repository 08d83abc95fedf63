"""Tait's equation of state for a weakly compressible fluid (Monaghan 1994, Batchelor 1967):

    p = B ((rho / rho0)^gamma - 1),    B = rho0 c0^2 / gamma          [Pa]

with gamma = 7 for water-like liquids.  ``c0`` is an *artificial* speed of
sound: a real liquid's (1500 m/s for water) would force a tiny time step, so
c0 is chosen about 10 times the largest flow speed expected, which keeps the
density variation ~ (U/c0)^2 ~ 1 % (Monaghan 1994).  :func:`artificial_sound_speed`
says how the speed is chosen.

The inverse, :func:`tait_density`, gives the density belonging to a pressure
(used for wall particles, whose pressure is extrapolated from the fluid).
"""
import math

from numba import prange

from .compiled import compiled


TAIT_GAMMA = 7.0


def artificial_sound_speed(expected_max_speed: float, factor: float) -> float:
    """c0 = factor * U [m s-1] (``factor`` ~ 10 keeps |rho/rho0 - 1| ~ 1 / factor^2)."""
    return float(factor) * float(expected_max_speed)


def free_fall_speed(gravity: float, height: float) -> float:
    """sqrt(2 g H) [m s-1]: the speed of a particle dropped through the fluid's height,
    the usual estimate of the largest speed of a gravity-driven free-surface flow."""
    return math.sqrt(2.0 * gravity * height) if gravity > 0.0 and height > 0.0 else 0.0


@compiled(parallel=True)
def tait_pressure(rho, rho0, b, rows, gamma, p):
    """Writes p = B_a ((rho_a/rho0_a)^gamma - 1) into the rows given (the fluid rows; B per particle)."""
    for a in prange(rows.shape[0]):
        i = rows[a]
        p[i] = b[i] * ((rho[i] / rho0[i]) ** gamma - 1.0)


@compiled(parallel=True)
def tait_density(p, rho0, b, rows, gamma, rho):
    """The inverse on the rows given (wall rows): rho = rho0 (1 + p / B)^(1/gamma).  A tension
    beyond -B (which no density can give) is held at rho = 1e-3 rho0, so that p / rho^2 stays finite."""
    floor = 1e-3 ** gamma
    for a in prange(rows.shape[0]):
        i = rows[a]
        rho[i] = rho0[i] * max(1.0 + p[i] / b[i], floor) ** (1.0 / gamma)
