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


#: the stored fronts of the case's four angles (``write_fronts``; read with ``load_fronts``)
FRONTS_FILE = "thin_film_slope_fronts.csv"
#: the grids of the stored fronts (cells over the case's 0.6 m plate)
FRONT_GRIDS = (300, 600, 1200)
#: the flow the stored fronts are of: the slope case's block (length B, height H), oil and gravity
STORED_FLOW = {"length": 0.05, "height": 0.010, "nu": 98.0e-6, "g": 9.8}


def write_fronts(path, thetas=(12.7, 19.5, 26.3, 33.1), length=STORED_FLOW["length"], height=STORED_FLOW["height"],
                 plate=0.6, nu=STORED_FLOW["nu"], g=STORED_FLOW["g"], sigma=20.9e-3, rho=965.0, times=None) -> None:
    """Solve the slope case's film at each angle, with the hydrostatic term, without and with
    surface tension, on the grids of ``FRONT_GRIDS``, and write L(t) = x_f - length with a
    header of provenance (``header_csv``'s format).  Takes a few minutes on one core:
    ``python -m sphbench.reference_data.thin_film_slope``."""
    import time
    from pathlib import Path

    times = np.round(np.arange(0.0, 2.5 + 1e-9, 0.05), 10) if times is None else np.asarray(times)
    rows = []
    t0 = time.perf_counter()
    for theta in thetas:
        for st in (0.0, sigma):
            for cells in FRONT_GRIDS:
                s = solve(length, height, plate, math.radians(theta), nu, g, times, cells=cells,
                          surface_tension=st, density=rho)
                rows += [(theta, int(st > 0), cells, float(t), float(f - length)) for t, f in zip(s.t, s.front)]
    seconds = time.perf_counter() - t0
    head = [
        "title: the slope case's lubrication model (thin-film equation with the along-slope hydrostatic term) "
        "solved from the release: front L(t) = x_f - B",
        "citation: thin-film equation of a gravity-driven film on an incline (Huppert 1982, Nature 300, 427; "
        "hydrostatic term as in Oron, Davis & Bankoff 1997, Rev. Mod. Phys. 69, 931)",
        "provenance: computed by sphbench.reference_data.thin_film_slope.write_fronts (finite volumes, upwind "
        f"along-slope flux, scipy BDF rtol 1e-6, precursor 1e-4 H, front threshold 10 precursors); {seconds:.0f} s",
        f"parameters: B = {length} m, H = {height} m, plate = {plate} m, nu = {nu} m2/s, g = {g} m/s2, "
        f"sigma = {sigma} N/m (surface_tension = 1 rows), rho = {rho} kg/m3",
        "columns: theta_deg [deg], surface_tension (0/1), cells (over the plate), t [s], L_m [m]",
        "caveat: lubrication only (no inertia: the flow has Re of about 1; no slump dynamics of the thick block)",
    ]
    path = Path(path)
    tmp = path.with_suffix(".tmp")
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.writelines(f"# {line}\n" for line in head)
        fh.write("theta_deg,surface_tension,cells,t,L_m\n")
        fh.writelines(f"{a:g},{b},{c},{t:.4f},{L:.7e}\n" for a, b, c, t, L in rows)
    tmp.replace(path)


def load_fronts(theta_deg: float, surface_tension: bool = False):
    """(t [s], {cells: L [m]}, L on the finest grid [m], the grids' spread [m]) of the stored
    fronts at ``theta_deg`` (one of the case's four angles).  The spread is the largest
    difference at each time between the finest grid and the two coarser ones: at 2.5 s it is
    0.2-1.7 mm (under 0.7 % of L; 600 against 1,200 cells: under 0.3 %), without a clean order (the front's threshold crossing moves by
    a fraction of a cell), so no Richardson extrapolation is made."""
    from .header_csv import read

    _, df = read(FRONTS_FILE)
    sel = df[(np.abs(df["theta_deg"] - theta_deg) < 1e-6) & (df["surface_tension"] == int(surface_tension))]
    if sel.empty:
        raise KeyError(f"no stored lubrication front at theta = {theta_deg:g} deg")
    by = {int(c): g.sort_values("t") for c, g in sel.groupby("cells")}
    t = by[FRONT_GRIDS[-1]]["t"].to_numpy()
    L = {c: g["L_m"].to_numpy() for c, g in by.items()}
    finest = L[FRONT_GRIDS[-1]]
    spread = np.max([np.abs(L[c] - finest) for c in FRONT_GRIDS[:-1]], axis=0)
    return t, L, finest, spread


if __name__ == "__main__":
    from pathlib import Path as _Path

    write_fronts(_Path(__file__).with_name(FRONTS_FILE))
