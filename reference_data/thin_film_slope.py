"""The slope's lubrication model solved numerically: a thin film of viscous liquid on an
inclined plate, from the case's actual release (a block against the back wall), with the
along-slope hydrostatic term and, as an option, surface tension.

Lubrication (Re << 1, thickness << length), no slip on the plate, no stress at the surface;
x down the plate from the back wall, h(x, t) normal to it, gravity g at theta from the normal:

    dh/dt + dq/dx = 0,   q = (g h^3 / (3 nu)) (sin(theta) - cos(theta) dh/dx + (sigma / (rho g)) d3h/dx3),

q = 0 at the back wall and at the far end (never reached).  Dropping the cos and sigma terms
gives Huppert's (1982) kinematic-wave equation, whose long-time similarity solution
(``huppert_slope``) this one tends to; keeping them adds the along-slope pressure of the
film's own depth, which slows the early slump from a 10 mm block.  (The equation is the
classical one for a gravity-driven film on an incline, e.g. Huppert 1982 (Nature 300, 427)
with the hydrostatic term of Oron, Davis & Bankoff 1997 (Rev. Mod. Phys. 69, 931), eq. 2.33
in their notation, written here from those physics; no code taken from anywhere.)

Method of lines: finite volumes of width dx, the along-slope flux upwind (its wave runs
down the plate), the face thickness cubed averaged between the two cells in the other terms, a precursor film of thickness ``precursor`` everywhere (the equation is degenerate at
h = 0; the front is where h crosses ``front_threshold``), and scipy's BDF integrator with the
Jacobian's band sparsity.  The volume is conserved to round-off by construction.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.sparse import diags


@dataclass
class FilmSolution:
    t: np.ndarray             # output times [s]
    x: np.ndarray             # cell centres [m]
    h: np.ndarray             # thickness, shape (len(t), len(x)) [m]
    front: np.ndarray         # front position x_f(t) [m] (h crosses the threshold)
    volume: np.ndarray        # integral of h over the plate per unit width [m2]
    cells: int
    steps: int


def _flux(h, dx, a, b, c, hydrostatic, capillary):
    """Face fluxes q_{i+1/2} for faces 1..N-1 (walls: 0).  a = g sin / 3nu, b = g cos / 3nu,
    c = sigma / (3 rho nu)."""
    h3 = 0.5 * (h[:-1] ** 3 + h[1:] ** 3)
    q = a * h[:-1] ** 3                       # down the plate: upwind (the wave moves downslope)
    if hydrostatic:
        q = q - b * h3 * (h[1:] - h[:-1]) / dx
    if capillary:
        # h_xxx at the face from the 4 cells around it (one-sided next to the walls: zero slope)
        hp = np.concatenate([[h[1]], h, [h[-2]]])          # mirror: dh/dx = 0 at the walls
        hxxx = (hp[3:] - 3.0 * hp[2:-1] + 3.0 * hp[1:-2] - hp[:-3]) / dx ** 3
        q = q + c * h3 * hxxx
    return q


def solve(length: float, height: float, plate: float, theta_rad: float, nu: float, g: float,
          times, cells: int = 600, hydrostatic: bool = True, surface_tension: float = 0.0, density: float = 1.0,
          precursor: float | None = None, front_threshold: float | None = None, initial=None,
          rtol: float = 1e-6) -> FilmSolution:
    """The film from a block of ``length`` x ``height`` against the back wall (or from
    ``initial(x)``, a thickness profile), on a plate of length ``plate``, at ``times``.

    ``surface_tension`` [N/m] with ``density`` [kg/m3] adds the capillary term; the precursor
    defaults to 1e-4 height (its volume: 0.1 % of the block's on the case's plate), the front
    threshold to 10 precursors."""
    dx = plate / cells
    x = (np.arange(cells) + 0.5) * dx
    b_film = 1e-4 * height if precursor is None else precursor
    threshold = 10.0 * b_film if front_threshold is None else front_threshold
    if initial is None:
        # the block, its edge spread over one cell (the cell the edge cuts gets its share)
        h0 = height * np.clip((length - (x - 0.5 * dx)) / dx, 0.0, 1.0)
    else:
        h0 = np.asarray(initial(x), dtype=float)
    h0 = np.maximum(h0, b_film)
    a = g * math.sin(theta_rad) / (3.0 * nu)
    b = g * math.cos(theta_rad) / (3.0 * nu)
    cap = surface_tension > 0.0
    c = surface_tension / (3.0 * density * nu) if cap else 0.0

    def rhs(_t, h):
        h = np.clip(h, 0.0, 10.0 * max(height, float(h0.max())))    # (a wild Newton trial of the integrator)
        q = np.zeros(cells + 1)
        q[1:-1] = _flux(h, dx, a, b, c, hydrostatic, cap)
        return -(q[1:] - q[:-1]) / dx

    band = 2 if cap else 1
    sparsity = diags([np.ones(cells - abs(k)) for k in range(-band, band + 1)], list(range(-band, band + 1)))
    times = np.asarray(times, dtype=float)
    sol = solve_ivp(rhs, (0.0, float(times[-1])), h0, method="BDF", t_eval=times, jac_sparsity=sparsity,
                    rtol=rtol, atol=1e-3 * b_film)
    if not sol.success:
        raise RuntimeError(f"thin-film integration failed: {sol.message}")
    h = sol.y.T
    front = np.array([_front(x, hk, threshold) for hk in h])
    return FilmSolution(t=sol.t, x=x, h=h, front=front, volume=h.sum(axis=1) * dx, cells=cells, steps=int(sol.nfev))


def _front(x, h, threshold):
    """The last crossing of ``threshold`` going down the plate, interpolated linearly."""
    above = np.flatnonzero(h > threshold)
    if len(above) == 0:
        return 0.0
    i = above[-1]
    if i + 1 >= len(x):
        return float(x[-1])
    return float(x[i] + (h[i] - threshold) / (h[i] - h[i + 1]) * (x[i + 1] - x[i]))
