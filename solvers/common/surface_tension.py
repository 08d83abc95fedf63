"""Laplace-pressure surface tension on free-surface particles (seed section 2.4,
after Hayashi 2008):  for a surface particle, take its neighbouring surface
particles, find the centre of curvature by a gradient method, take the radius
R and give the particle the Laplace pressure p_l = gamma / R  (2D, eq. 11).

What the seed leaves open, and what is done here:

* **Which particles.**  The surface layer for the fit is the *outermost*
  layer only: particles flagged by the centroid offset of eq. (10) (0.15 d)
  with nothing ahead of them along their normal (:func:`surface_layer`).  With
  the solver's support 2h eq. (10) flags two layers, and a circle fitted
  through two layers R and R - d is wrong; eq. (10) with support h flags one
  layer of a lattice but loses most of a drop's rim once the particles leave
  the lattice (measured: 24 of 63 rim particles flagged, 16 of them isolated).
  The outward unit normal n is the direction away from the kernel centroid.
* **The fit.**  The points are the particle and its surface neighbours within
  ``fit_radius`` (a backend option; 8 d by default: on a drop of R0 = 20 d the
  fit over 4 d gave a mean kappa R0 of 0.85 once the rim had left the lattice,
  8 d gave 1.02-1.03; a circle fit is exact on a circle whatever the arc, so a
  longer arc only averages the particle-scale ripple), in the particle's tangent/normal frame
  (xi along the tangent, eta along n).  A least-squares parabola
  eta = a + b xi + c xi^2 gives a first curvature kappa0 = -2c/(1+b^2)^(3/2),
  finite for a flat surface; from the centre it implies, the geometric
  least-squares circle  min_c sum_k (|r_k - c| - R(c))^2,  R(c) = mean_k |r_k - c|,
  is found by Gauss-Newton iterations (a gradient method with the Hessian
  approximated by J^T J; the seed names no particular one).
* **Sign.**  kappa = +1/R when the centre of curvature lies on the liquid side
  (a convex surface: the liquid's pressure is raised, p_l > 0) and -1/R when
  it lies on the gas side (concave: p_l < 0).
* **Nearly flat surfaces** (R -> infinity): when |kappa0| times the fit radius
  is below 1e-3 (R > 1000 fit radii) the circle fit is skipped and kappa0 is
  used: it goes smoothly through zero, so a flat surface gets p_l = 0 with no
  threshold jump.  A fit that wanders off (R above the same bound) falls back
  to kappa0 likewise.
* **Isolated surface particles** (fewer than two surface neighbours: a drop of
  one or two particles, a splash): no curvature can be fitted; p_l = 0.
* **How p_l acts** (backend option ``capillary_force``; the default is
  ``surface-energy``, with walls too: on a half-drop standing on a wall, R0 = 10 d
  and 20 d, its contact angle is 88 and 82 degrees on average over 0.3-0.6 s (it
  still creeps: -8.8 and -8.6 degrees over that window; with the 'support' wall
  normal -8.8 and -0.5) and the pressure +5.1 % and +0.3 % of gamma/R, where
  ``kernel-gradient`` let it spread to 74 degrees at -27 % and -16 %;
  ``sessile_drop``.  On the drop at rest, R0 = 10 d and 20 d, the pressure jump was -1.0 % and
  +0.2 % of gamma/R0 with ``surface-energy``, +6.0 % and +2.9 % with ``kernel-gradient``
  (spurious speed 5.7e-5 and 4.7e-3 m/s) and +0.5 % and -10.3 % with ``layer``
  (diverging; 6.3e-3 and 6.2e-3 m/s): see :func:`kernel_gradient_acceleration`).  The pressure in this method is
  not a field one can set on a particle (the correction's pressure is a
  numerical device, the physical pressure is recovered afterwards), so the
  Laplace pressure enters as the force it exerts.  ``layer``: the jump p_l across the interface acts
  on the length of surface l_i each surface particle stands for (per unit
  depth), along -n:  a_i = -p_l,i l_i n_i / m_i, with l_i the mean spacing of
  the layer along the fitted curve.  Summed over the layer this is exactly the
  CSF force gamma kappa n delta_s (Brackbill et al. 1992) with the surface delta
  spread over one particle layer; the incompressibility correction then holds
  the interior at the pressure that balances it (checked on a drop at rest
  against Young-Laplace, ``benchmarks/cases/drop_at_rest.toml``).  With l_i = d
  instead (one spacing per surface particle) the drop's pressure came out 5 %
  low at R0 = 20 d: its rim held 112-122 layer particles for 126 d of perimeter.
  Even with l_i the layer itself crowds along the rim (nearest neighbours 0.5-0.7
  d) and carries a higher recovered pressure than the interior, which then sits
  below gamma/R0 (-10 % at R0 = 20 d); ``kernel-gradient`` spreads the force over
  the truncated-kernel layers exactly as the solver's pressure force does.
  ``surface-energy``: minus the gradient of gamma times the length of the polygon
  through the outermost layer (:func:`surface_chain`,
  :func:`surface_energy_acceleration`): each particle is pulled by gamma towards
  each of its two neighbours along the surface, which is the Laplace pressure of
  the circle through the three on the arc the particle stands for.  Unlike the
  fitted forces it is pairwise along the edges, so on a closed surface (a free
  body) it has no resultant and no torque and does no net work over a cycle; and it
  restores ripples shorter than the fit radius,
  which the fitted curvature does not see: see ``drop_oscillation``.  Where the
  polygon is open (it ends on a wall, or the layer has a gap) its end particles
  are pulled by their end edge where they lie next to a wall (a neutral wall:
  contact angle 90 degrees) and not where the layer has a gap (backend option
  ``capillary_chain_ends``, default ``"neutral"``; ``"pull"`` pulls all ends,
  ``"free"`` none: see :func:`surface_energy_acceleration`).  On the drops no
  chain end occurred: all three give the same result, bit for bit.  The curvature
  fit is then needed only for the ``curvature`` output, and runs at output
  times only.
"""
import math
from typing import NamedTuple

import numpy as np
from numba import prange

from ..interface import FLUID
from .compiled import compiled
from .free_surface import centroid_shift
from .kernels import dw_m4, dw_m4_tc, w_m4
from .neighbours import build_neighbour_list

FLAT_LIMIT = 1.0e-3        # |kappa| * fit_radius below which the surface counts as flat
# A neighbour's normal must point to the same side (n_i . n_j > SAME_SIDE) to join the fit.
# Not 0: at a lattice corner the normals of the two faces are perpendicular and their dot
# product is rounding (+-1e-16), so the corner's fit took a face particle or not by the
# sign of a rounding error: mirror images of a symmetric scene fitted different point
# sets (curvature 39.1 against 37.9 1/m on the conformance collapse at t = 0).
SAME_SIDE = 1.0e-9
MAX_FIT_POINTS = 64
GAUSS_NEWTON_ITERATIONS = 30
END_PULL = 0       # chain ends: every end pulled by its end edge (the open polygon's energy)
END_FREE = 1       # no end pulled
END_NEUTRAL = 2    # an end next to a wall pulled (a neutral wall: contact angle 90 degrees), a gap's end not
MODE_LAYER = 0             # how the Laplace pressure acts (:func:`capillary_acceleration`)
MODE_KERNEL_GRADIENT = 1
MODE_SURFACE_ENERGY = 2


class Capillary(NamedTuple):
    """Surface tension as a step loop carries it: its settings and work arrays
    (length-1 arrays when the case has no surface tension: :func:`capillary_work`)."""
    on: bool
    mode: int                  # MODE_LAYER, MODE_KERNEL_GRADIENT or MODE_SURFACE_ENERGY
    gamma: np.ndarray          # (N,) [N m-1]
    threshold: float           # centroid offset of the surface layer [m]
    fit_radius: float          # [m]
    smoothing: int             # passes of curvature smoothing
    balance: bool              # remove the net force (free bodies only)
    chain_ends: int            # END_PULL, END_FREE or END_NEUTRAL (surface-energy)
    support_normal: bool       # the wall normal at a contact line (surface-energy, neutral ends)
    flags: np.ndarray          # (N,) int8 outermost layer
    normal: np.ndarray         # (N, 2)
    kappa: np.ndarray          # (N,) [m-1]
    fit_status: np.ndarray     # (N,) int64
    length: np.ndarray         # (N,) [m]
    acc: np.ndarray            # (N, 2) [m s-2]
    side: np.ndarray           # (N, 2) int64 polygon neighbours


def capillary_work(on: bool, n: int, gamma, mode: int = MODE_LAYER, threshold: float = 0.0,
                   fit_radius: float = 0.0, smoothing: int = 0, balance: bool = False,
                   chain_ends: int = END_NEUTRAL, support_normal: bool = False) -> Capillary:
    """A :class:`Capillary` for ``n`` particles (``gamma`` per particle), or an idle one."""
    m = n if on else 1
    return Capillary(on=on, mode=mode, gamma=np.asarray(gamma, dtype=np.float64) if on else np.zeros(1),
                     threshold=threshold, fit_radius=fit_radius, smoothing=smoothing, balance=on and balance,
                     chain_ends=chain_ends, support_normal=support_normal,
                     flags=np.zeros(m, dtype=np.int8), normal=np.zeros((m, 2)), kappa=np.zeros(m),
                     fit_status=np.zeros(m, dtype=np.int64), length=np.zeros(m), acc=np.zeros((m, 2)),
                     side=np.full((m, 2), -1, dtype=np.int64))


@compiled()
def surface_layer(pos, kind, rows, start, index, hk, threshold, flags, normal):
    """:func:`outermost_layer` with walls covering: the layer of the surface tension, whose
    contact line is the walls' business."""
    outermost_layer(pos, kind, rows, start, index, hk, threshold, True, flags, normal)


@compiled(parallel=True)
def outermost_layer(pos, kind, rows, start, index, hk, threshold, walls_cover, flags, normal):
    """Flag the outermost layer of fluid particles and give each fluid particle
    its outward unit normal (zero where the centroid offset vanishes).

    A particle is in the layer when (i) its centroid offset, eq. (10) with the
    solver's kernel, exceeds ``threshold`` [m] (it is near the surface), and
    (ii) no other particle, fluid or (when ``walls_cover``) wall, lies in the 45-degree
    cone ahead of it along its normal within the kernel support (nothing between it and
    the gas: the test of Marrone et al. 2010's "umbrella" in a simpler form).  Without
    ``walls_cover`` a fluid particle whose cone holds only wall (the tip of a front running
    over a floor, a corner particle under a wall that goes on into the gas) is in the layer.  The
    normal is the direction away from the kernel centroid.  ``rows``: the fluid rows
    (every other row gets no flag and a zero normal)."""
    support = 2.0 * hk
    for i in prange(pos.shape[0]):
        normal[i, 0] = 0.0
        normal[i, 1] = 0.0
        flags[i] = 0
    for a in prange(rows.shape[0]):
        i = rows[a]
        sx, sy, sw = centroid_shift(pos, start, index, i, hk)
        off = math.sqrt(sx * sx + sy * sy)
        if off <= 0.0:
            continue
        # the centroid lies inside the liquid: the outward normal points away from it
        nx = -sx / off
        ny = -sy / off
        normal[i, 0] = nx
        normal[i, 1] = ny
        if off / sw <= threshold:
            continue
        covered = False
        for k in range(start[i], start[i + 1]):
            j = index[k]
            if not walls_cover and kind[j] != FLUID:
                continue
            dx = pos[j, 0] - pos[i, 0]
            dy = pos[j, 1] - pos[i, 1]
            if dx * dx + dy * dy < support * support:
                ahead = dx * nx + dy * ny
                side = abs(-dx * ny + dy * nx)
                if ahead > side:
                    covered = True
                    break
        if not covered:
            flags[i] = 1


@compiled()
def _parabola_curvature(xi, eta, m):
    """Least-squares eta = a + b xi + c xi^2 through m points; returns
    (ok, a, b, kappa0) with kappa0 > 0 for a surface bending away from +eta."""
    s0 = float(m)
    s1 = s2 = s3 = s4 = 0.0
    t0 = t1 = t2 = 0.0
    for k in range(m):
        x = xi[k]
        x2 = x * x
        s1 += x
        s2 += x2
        s3 += x2 * x
        s4 += x2 * x2
        t0 += eta[k]
        t1 += x * eta[k]
        t2 += x2 * eta[k]
    # Cramer's rule on the 3x3 normal equations
    det = s0 * (s2 * s4 - s3 * s3) - s1 * (s1 * s4 - s3 * s2) + s2 * (s1 * s3 - s2 * s2)
    scale = s2 * s2 * s2 / (s0 * s0) if s0 > 0 else 0.0
    if scale <= 0.0 or abs(det) <= 1e-12 * scale * s0:
        return False, 0.0, 0.0, 0.0
    da = t0 * (s2 * s4 - s3 * s3) - s1 * (t1 * s4 - s3 * t2) + s2 * (t1 * s3 - s2 * t2)
    db = s0 * (t1 * s4 - t2 * s3) - t0 * (s1 * s4 - s3 * s2) + s2 * (s1 * t2 - t1 * s2)
    dc = s0 * (s2 * t2 - s3 * t1) - s1 * (s1 * t2 - s3 * t0) + t0 * (s1 * s3 - s2 * s2)
    a = da / det
    b = db / det
    c = dc / det
    return True, a, b, -2.0 * c / (1.0 + b * b) ** 1.5


@compiled()
def fit_curvature(xi, eta, m, fit_radius):
    """Signed curvature [1/m] of the points (xi, eta), k < m, given in the frame of
    the particle at the origin with eta along its outward normal.

    Returns (kappa, status): status 0 = circle fit, 1 = flat (parabola kappa0 used),
    2 = too few points or degenerate (kappa = 0)."""
    if m < 3:
        return 0.0, 2
    ok, a, b, k0 = _parabola_curvature(xi, eta, m)
    if not ok:
        return 0.0, 2
    r_max = fit_radius / FLAT_LIMIT
    if abs(k0) * fit_radius < FLAT_LIMIT:
        return k0, 1
    # initial centre: 1/kappa0 from the parabola's vertex along its inward normal
    norm = math.sqrt(1.0 + b * b)
    cx = (b / norm) / k0
    cy = a - (1.0 / norm) / k0
    radius = 0.0
    for it in range(GAUSS_NEWTON_ITERATIONS):
        # residuals r_k = d_k - mean(d), Jacobian J_k = -(u_k - mean(u))
        dm = 0.0
        ux = 0.0
        uy = 0.0
        for k in range(m):
            ex = xi[k] - cx
            ey = eta[k] - cy
            dk = math.sqrt(ex * ex + ey * ey)
            if dk == 0.0:
                return k0, 1
            dm += dk
            ux += ex / dk
            uy += ey / dk
        dm /= m
        ux /= m
        uy /= m
        jxx = jxy = jyy = gx = gy = 0.0
        for k in range(m):
            ex = xi[k] - cx
            ey = eta[k] - cy
            dk = math.sqrt(ex * ex + ey * ey)
            ax = -(ex / dk - ux)
            ay = -(ey / dk - uy)
            res = dk - dm
            jxx += ax * ax
            jxy += ax * ay
            jyy += ay * ay
            gx += ax * res
            gy += ay * res
        det = jxx * jyy - jxy * jxy
        radius = dm
        if det <= 1e-300:
            break
        stepx = -(jyy * gx - jxy * gy) / det
        stepy = -(-jxy * gx + jxx * gy) / det
        cx += stepx
        cy += stepy
        if math.sqrt(stepx * stepx + stepy * stepy) < 1e-10 * max(dm, fit_radius):
            break
    # final radius at the final centre
    dm = 0.0
    for k in range(m):
        dm += math.sqrt((xi[k] - cx) ** 2 + (eta[k] - cy) ** 2)
    radius = dm / m
    if not (radius > 0.0) or radius > r_max or not math.isfinite(radius):
        return k0, 1
    # convex (centre on the liquid side, eta < 0 at the particle's own tangent) -> +1/R
    return (1.0 / radius if cy < 0.0 else -1.0 / radius), 0


@compiled(parallel=True)
def surface_curvature(pos, kind, flags, normal, start, index, fit_radius, kappa, fit_status, length):
    """Signed curvature of every flagged surface particle (0 elsewhere), and the
    length of surface each one stands for.

    The fit takes the surface neighbours within ``fit_radius`` on the same side
    (n_i . n_j > 0: the far side of a thin sheet or filament is not the same
    surface).  ``length[i]`` is the arc length of the fitted curve between the
    outermost fit points divided by the number of gaps (the mean spacing of the
    layer along the surface; d on a lattice), 0 for isolated particles.
    ``fit_status``: -1 not a surface particle, 0 circle fit, 1 flat, 2 isolated."""
    n = pos.shape[0]
    for i in prange(n):
        kappa[i] = 0.0
        length[i] = 0.0
        fit_status[i] = -1
        if kind[i] != FLUID or flags[i] == 0:
            continue
        nx = normal[i, 0]
        ny = normal[i, 1]
        xi = np.zeros(MAX_FIT_POINTS)
        eta = np.zeros(MAX_FIT_POINTS)
        m = 1                      # the particle itself at the origin
        for k in range(start[i], start[i + 1]):
            j = index[k]
            if kind[j] != FLUID or flags[j] == 0 or m >= MAX_FIT_POINTS:
                continue
            if normal[j, 0] * nx + normal[j, 1] * ny <= SAME_SIDE:
                continue
            dx = pos[j, 0] - pos[i, 0]
            dy = pos[j, 1] - pos[i, 1]
            if dx * dx + dy * dy < fit_radius * fit_radius:
                xi[m] = -dx * ny + dy * nx      # tangent t = (-n_y, n_x)
                eta[m] = dx * nx + dy * ny
                m += 1
        kappa[i], fit_status[i] = fit_curvature(xi, eta, m, fit_radius)
        if m >= 2:
            lo = 0.0
            hi = 0.0
            for k in range(m):
                lo = min(lo, xi[k])
                hi = max(hi, xi[k])
            k_abs = abs(kappa[i])
            if k_abs * hi < 1.0 and k_abs * -lo < 1.0 and k_abs > 0.0:
                arc = (math.asin(hi * k_abs) - math.asin(lo * k_abs)) / k_abs
            else:
                arc = hi - lo
            length[i] = arc / (m - 1)


@compiled(parallel=True)
def smooth_curvature(pos, kind, flags, fit_status, start, index, hk, kappa, work):
    """One pass of kernel-weighted averaging of the fitted curvature over the
    surface particle and its surface neighbours (those with a fit: isolated
    particles keep 0 and do not count).  A particle-scale ripple of the surface
    layer gives a circle fit through a few points a large curvature of either
    sign; the average keeps the resolved curvature and removes that noise."""
    n = pos.shape[0]
    support = 2.0 * hk
    for i in prange(n):
        work[i] = kappa[i]
        if kind[i] != FLUID or flags[i] == 0 or fit_status[i] == 2:
            continue
        sw = w_m4(0.0, hk)
        sk = sw * kappa[i]
        for k in range(start[i], start[i + 1]):
            j = index[k]
            if kind[j] != FLUID or flags[j] == 0 or fit_status[j] == 2:
                continue
            dx = pos[j, 0] - pos[i, 0]
            dy = pos[j, 1] - pos[i, 1]
            r = math.sqrt(dx * dx + dy * dy)
            if r < support:
                w = w_m4(r, hk)
                sw += w
                sk += w * kappa[j]
        work[i] = sk / sw
    for i in prange(n):
        kappa[i] = work[i]


@compiled()
def surface_curvature_field(pos, kind, rows, start, index, hk, threshold, fit_radius, smoothing,
                            flags, normal, kappa, fit_status, length):
    """The whole surface-tension geometry of one step: the surface layer and its
    normals (from the solver's neighbour list), then the curvature fit over the
    surface particles alone, within ``fit_radius`` (which may exceed the kernel
    support: a list of surface-surface pairs is built for it), then
    ``smoothing`` passes of kernel averaging.  Fills ``flags``, ``normal``,
    ``kappa``, ``fit_status`` and ``length`` for every row (``rows``: the fluid rows)."""
    surface_layer(pos, kind, rows, start, index, hk, threshold, flags, normal)
    idx = np.flatnonzero(flags)
    m = idx.shape[0]
    kappa[:] = 0.0
    length[:] = 0.0
    fit_status[:] = -1
    if m == 0:
        return
    sub_pos = np.empty((m, 2))
    sub_normal = np.empty((m, 2))
    for a in range(m):
        sub_pos[a, 0] = pos[idx[a], 0]
        sub_pos[a, 1] = pos[idx[a], 1]
        sub_normal[a, 0] = normal[idx[a], 0]
        sub_normal[a, 1] = normal[idx[a], 1]
    sub_kind = np.zeros(m, dtype=np.int8)        # FLUID
    sub_flags = np.ones(m, dtype=np.int8)
    s_start, s_index = build_neighbour_list(sub_pos, sub_kind, max(fit_radius, 2.0 * hk))
    sub_kappa = np.zeros(m)
    sub_status = np.zeros(m, dtype=np.int64)
    sub_length = np.zeros(m)
    surface_curvature(sub_pos, sub_kind, sub_flags, sub_normal, s_start, s_index, fit_radius, sub_kappa, sub_status,
                      sub_length)
    work = np.zeros(m)
    for _ in range(smoothing):
        smooth_curvature(sub_pos, sub_kind, sub_flags, sub_status, s_start, s_index, hk, sub_kappa, work)
    for a in range(m):
        kappa[idx[a]] = sub_kappa[a]
        fit_status[idx[a]] = sub_status[a]
        length[idx[a]] = sub_length[a]


@compiled(parallel=True)
def laplace_acceleration(kind, flags, normal, kappa, length, gamma, mass, acc):
    """a_i = -gamma_i kappa_i l_i n_i / m_i on surface particles, 0 elsewhere (m s-2):
    the pressure jump p_l = gamma kappa on the length l_i of surface the particle
    stands for (per unit depth)."""
    for i in prange(kind.shape[0]):
        acc[i, 0] = 0.0
        acc[i, 1] = 0.0
        if kind[i] == FLUID and flags[i] == 1:
            f = gamma[i] * kappa[i] * length[i] / mass[i]
            acc[i, 0] = -f * normal[i, 0]
            acc[i, 1] = -f * normal[i, 1]


@compiled(parallel=True)
def kernel_gradient_acceleration(pos, kind, flags, kappa, gamma, mass, rho, rows, start, index, hk, grad_mode, acc):
    """The Laplace pressure as the pressure of the missing gas side, in the
    solver's own pressure operator: a_i = (2 p_l,i / rho_i) sum_j (m_j/rho_j) grad_i W_ij.

    A uniform pressure P in the symmetric pressure force -sum_j m_j (p_i/rho_i^2 +
    p_j/rho_j^2) grad_i W_ij pushes the particles near a free surface outward by
    exactly -(2P/rho_i) sum_j (m_j/rho_j) grad_i W_ij (their kernel is truncated on
    the gas side); this force is its opposite with P = p_l, so a liquid held at the
    Laplace pressure is in equilibrium particle by particle, the second and third
    layers included (not only the outermost one).  p_l,i is gamma times the kernel
    average of the fitted curvature of the surface-layer particles within the
    support (fluid particles with none take 0; deep in the liquid the gradient sum
    vanishes anyway).  Wall neighbours fill the kernel like fluid ones.
    ``grad_mode`` is the correction's kernel gradient (0 M4, 1 Thomas-Couchman); ``rows``
    the fluid rows."""
    support = 2.0 * hk
    for i in prange(pos.shape[0]):
        acc[i, 0] = 0.0
        acc[i, 1] = 0.0
    for a in prange(rows.shape[0]):
        i = rows[a]
        pl = _local_laplace_pressure(pos, kind, flags, kappa, gamma, start, index, hk, i)
        if pl == 0.0:
            continue
        gx = 0.0
        gy = 0.0
        for k in range(start[i], start[i + 1]):
            j = index[k]
            dx = pos[i, 0] - pos[j, 0]
            dy = pos[i, 1] - pos[j, 1]
            r = math.sqrt(dx * dx + dy * dy)
            if r >= support or r == 0.0:
                continue
            dw = dw_m4_tc(r, hk) if grad_mode == 1 else dw_m4(r, hk)
            f = mass[j] / rho[j] * dw / r
            gx += f * dx
            gy += f * dy
        acc[i, 0] = 2.0 * pl / rho[i] * gx
        acc[i, 1] = 2.0 * pl / rho[i] * gy


@compiled(inline="always")
def _local_laplace_pressure(pos, kind, flags, kappa, gamma, start, index, hk, i):
    """p_l,i = gamma_i times the kernel average of the fitted curvature of the surface-layer
    particles (``flags``) within i's support, i itself included [Pa]; 0 with none."""
    support = 2.0 * hk
    sw = 0.0
    sk = 0.0
    if flags[i] == 1:
        sw = w_m4(0.0, hk)
        sk = sw * kappa[i]
    for k in range(start[i], start[i + 1]):
        j = index[k]
        dx = pos[i, 0] - pos[j, 0]
        dy = pos[i, 1] - pos[j, 1]
        r = math.sqrt(dx * dx + dy * dy)
        if r >= support or r == 0.0:
            continue
        if kind[j] == FLUID and flags[j] == 1:
            w = w_m4(r, hk)
            sw += w
            sk += w * kappa[j]
    return gamma[i] * sk / sw if sw > 0.0 else 0.0


@compiled(parallel=True)
def local_laplace_pressure(pos, kind, flags, kappa, gamma, rows, start, index, hk, out):
    """The local Laplace pressure p_l [Pa] of :func:`kernel_gradient_acceleration` at each of
    ``rows`` (into ``out``), from the surface layer ``flags`` and its fitted ``kappa``."""
    for a in prange(rows.shape[0]):
        out[a] = _local_laplace_pressure(pos, kind, flags, kappa, gamma, start, index, hk, rows[a])


@compiled()
def _layer_rows(kind, flags):
    """The fluid rows of the outermost layer (int32)."""
    return np.flatnonzero((kind == FLUID) & (flags != 0)).astype(np.int32)


@compiled(parallel=True)
def surface_chain(pos, kind, flags, normal, start, index, hk, side):
    """The surface polygon of the outermost layer: for every layer particle, its nearest
    layer neighbour ahead along the tangent t = (-n_y, n_x) (``side[i, 0]``) and behind
    (``side[i, 1]``), within the kernel support; -1 where there is none."""
    support = 2.0 * hk
    for i in prange(kind.shape[0]):
        side[i, 0] = -1
        side[i, 1] = -1
    layer = _layer_rows(kind, flags)     # the work is on the layer: share it among the threads
    for a in prange(layer.shape[0]):
        i = layer[a]
        tx = -normal[i, 1]
        ty = normal[i, 0]
        best_a = support
        best_b = support
        for k in range(start[i], start[i + 1]):
            j = index[k]
            if j == i or kind[j] != FLUID or flags[j] == 0:
                continue
            dx = pos[j, 0] - pos[i, 0]
            dy = pos[j, 1] - pos[i, 1]
            r = math.sqrt(dx * dx + dy * dy)
            if r >= support or r == 0.0:
                continue
            if dx * tx + dy * ty > 0.0:
                if r < best_a:
                    best_a = r
                    side[i, 0] = j
            elif r < best_b:
                best_b = r
                side[i, 1] = j


@compiled(parallel=True)
def surface_energy_acceleration(pos, kind, flags, side, start, index, gamma, mass, hk, ends, support_normal, acc):
    """a_i = -(1/m_i) d(gamma P)/dr_i, P the length of the surface polygon (per unit depth;
    where a third particle names i, i has three edges and P is the length of that edge graph).

    The polygon's edges join each layer particle to its neighbours of
    :func:`surface_chain` (an edge is kept when either end names the other, so
    both ends agree on it); every edge pulls its two ends towards each other with
    the force gamma.  Summed at a particle of a smooth surface the two pulls are
    gamma (e_+ + e_-) = gamma kappa ds n_in: the Laplace pressure gamma kappa, with
    kappa the curvature of the circle through the particle and its two
    neighbours, on the arc ds it stands for.  Being the gradient of an energy, the
    force does no net work over a closed path while the edges stay the same (they are
    found anew every step), and being pairwise along the edges
    it has no resultant and no torque, on a closed polygon: at the ends of an open
    one (below) the end pulls are changed, and the resultant is then the line
    tension the wall takes.

    ``ends``: what acts on a particle with one edge, the end of an open chain.
    Its end edge would pull it along the interface with the whole tension gamma
    (87 m s-2 for the slope's oil at d = 0.5 mm, where the curvature force is
    gamma kappa d / m_i).

    * Where the chain ends on a wall (a contact line: a wall particle within
      0.75 h_k) the pull is right for a *neutral* wall (solid-gas and solid-liquid
      tensions equal, equilibrium contact angle 90 degrees): the wall takes its normal
      part (so only the part along the wall is applied: the normal part, a force
      gamma on one particle, would lift it off the wall against the fluid's pressure
      alone; the wall normal is the kernel-weighted mean direction from those wall
      particles), and its part along the wall, gamma cos(theta), turns the contact
      angle theta back to 90 degrees.  The end
      particle also carries the pressure on its half spacing of interface, p_l d / 2
      outward, which the pull's tangential part gamma sin(d / 2R) balances at 90
      degrees.  Without the pull a half-drop on a wall spreads (``sessile_drop``, R0 =
      10 d, no gravity: contact angle 53.6 degrees over 0.3-0.6 s with ``END_FREE``,
      88.0 with ``END_NEUTRAL``, 81.9 at 20 d; the fitted ``kernel-gradient`` 73.6
      and 74.4).
    * Where the layer has a gap (an end with no wall particle within 0.75 h_k),
      the pull would draw the end away from the gap and open it further;
      with no pull the pressure on the end's half spacing pushes it into the gap.

    ``END_NEUTRAL`` (the default) pulls the ends next to a wall and not the others;
    ``END_PULL`` pulls all (the open polygon's energy: for free liquid bodies, whose
    rim closes, so that it has no ends); ``END_FREE`` none.  No wall energy gamma cos(theta_e) for other contact
    angles is modelled (the seed models none)."""
    for i in prange(kind.shape[0]):
        acc[i, 0] = 0.0
        acc[i, 1] = 0.0
    layer = _layer_rows(kind, flags)
    for a in prange(layer.shape[0]):
        i = layer[a]
        fx = 0.0
        fy = 0.0
        edges = 0
        for k in range(start[i], start[i + 1]):
            j = index[k]
            if j == i or kind[j] != FLUID or flags[j] == 0:
                continue
            if not (side[i, 0] == j or side[i, 1] == j or side[j, 0] == i or side[j, 1] == i):
                continue
            dx = pos[j, 0] - pos[i, 0]
            dy = pos[j, 1] - pos[i, 1]
            r = math.sqrt(dx * dx + dy * dy)
            if r == 0.0:
                continue
            g = 0.5 * (gamma[i] + gamma[j])
            fx += g * dx / r
            fy += g * dy / r
            edges += 1
        if edges < 2 and ends != END_PULL:
            if ends == END_FREE:
                continue
            # a wall next to the end?  (a wall particle within 0.75 h_k: 1.5 d at h = 2 d)
            # The wall's normal: the kernel-weighted mean of the directions r_i - r_j from
            # those particles, or (support_normal) minus the kernel gradient summed over
            # every wall particle within the support, which a particle sliding along a flat
            # lattice wall does not tilt
            wx = 0.0
            wy = 0.0
            near = False
            for k in range(start[i], start[i + 1]):
                j = index[k]
                if kind[j] != FLUID:
                    dx = pos[i, 0] - pos[j, 0]
                    dy = pos[i, 1] - pos[j, 1]
                    r = math.sqrt(dx * dx + dy * dy)
                    if r == 0.0:
                        continue
                    if r < 0.75 * hk:
                        near = True
                        if not support_normal:
                            w = w_m4(r, hk)
                            wx += w * dx / r
                            wy += w * dy / r
                    if support_normal and r < 2.0 * hk:
                        w = -dw_m4(r, hk)
                        wx += w * dx / r
                        wy += w * dy / r
            wn = math.sqrt(wx * wx + wy * wy)
            if not near or wn == 0.0:
                continue          # the end of a gap in the layer: no pull
            wx /= wn
            wy /= wn
            # the wall takes the pull's normal part itself; its part along the wall acts
            fn = fx * wx + fy * wy
            fx -= fn * wx
            fy -= fn * wy
        acc[i, 0] = fx / mass[i]
        acc[i, 1] = fy / mass[i]


@compiled()
def remove_net_force(kind, flags, mass, acc):
    """Subtract the net capillary force, shared equally among the fluid particles
    that carry one (the surface layer with ``layer``; every particle with a
    truncated kernel near the surface with ``kernel-gradient``).

    For a free liquid body (a surface that closes on itself, no wall) the exact
    capillary force has no resultant (the integral of kappa n ds over a closed curve
    vanishes); the fit's particle-scale noise leaves one, which pushes the body off
    (an elliptical water drop at R0 = 10 d: its centre drifted 0.4 R0 in 0.3 s).
    Where a surface meets a wall the resultant is the contact-line force and is not
    zero: the backend refuses this on scenes with walls.  ``flags`` is not used."""
    fx = 0.0
    fy = 0.0
    count = 0
    for i in range(kind.shape[0]):
        if kind[i] == FLUID and (acc[i, 0] != 0.0 or acc[i, 1] != 0.0):
            fx += mass[i] * acc[i, 0]
            fy += mass[i] * acc[i, 1]
            count += 1
    if count == 0:
        return
    fx /= count
    fy /= count
    for i in range(kind.shape[0]):
        if kind[i] == FLUID and (acc[i, 0] != 0.0 or acc[i, 1] != 0.0):
            acc[i, 0] -= fx / mass[i]
            acc[i, 1] -= fy / mass[i]


def capillary_dt_limit(rho, gamma, hk):
    """Brackbill et al. (1992)'s capillary time-step bound, 0.25 sqrt(rho h^3 / (2 pi gamma)) [s]
    (with the kernel scale h_k as the resolved length; Morris 2000 uses the same for SPH)."""
    if gamma <= 0.0:
        return float("inf")
    return 0.25 * math.sqrt(rho * hk ** 3 / (2.0 * math.pi * gamma))


@compiled()
def capillary_acceleration(pos, kind, mass, rho, nl, hk, grad_mode, cap):
    """The capillary acceleration of the surface layer at ``pos`` into ``cap.acc``, by
    ``cap.mode`` (``nl``: the ``common.neighbours.NeighbourList``; ``grad_mode``: the
    solver's pressure kernel gradient, for the kernel-gradient mode)."""
    if cap.mode == MODE_SURFACE_ENERGY:    # the layer and its normals only: no fit needed for the force
        surface_layer(pos, kind, nl.fluid, nl.start, nl.index, hk, cap.threshold, cap.flags, cap.normal)
        surface_chain(pos, kind, cap.flags, cap.normal, nl.start, nl.index, hk, cap.side)
        surface_energy_acceleration(pos, kind, cap.flags, cap.side, nl.start, nl.index, cap.gamma, mass, hk,
                                    cap.chain_ends, cap.support_normal, cap.acc)
    else:
        surface_curvature_field(pos, kind, nl.fluid, nl.start, nl.index, hk, cap.threshold, cap.fit_radius,
                                cap.smoothing, cap.flags, cap.normal, cap.kappa, cap.fit_status, cap.length)
        if cap.mode == MODE_LAYER:
            laplace_acceleration(kind, cap.flags, cap.normal, cap.kappa, cap.length, cap.gamma, mass, cap.acc)
        else:
            kernel_gradient_acceleration(pos, kind, cap.flags, cap.kappa, cap.gamma, mass, rho, nl.fluid,
                                         nl.start, nl.index, hk, grad_mode, cap.acc)
    if cap.balance:
        remove_net_force(kind, cap.flags, mass, cap.acc)


@compiled()
def fit_frame_curvature(pos, kind, nl, hk, cap):
    """The fitted curvature of the surface layer (``cap.kappa``), for an output frame."""
    surface_curvature_field(pos, kind, nl.fluid, nl.start, nl.index, hk, cap.threshold, cap.fit_radius,
                            cap.smoothing, cap.flags, cap.normal, cap.kappa, cap.fit_status, cap.length)
