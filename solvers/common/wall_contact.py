"""Wall contact: the non-penetration condition of a wall, as a constraint on the wall's
share of a fluid particle's density.

Why a constraint of its own.  A wall is layers of fixed particles; it repels fluid through
the pressure of the density constraint (``density_correction``, ``walls``).  A fluid particle
whose kernel is truncated (a thin film, the tip of a surge, a contact line) is under-dense:
one layer of fluid on a flat wall has 0.34 rho0 from the fluid and 0.33 rho0 from the wall
(M4, h_k = 2 d), so it carries no compressive pressure and nothing holds it off the wall: it
sinks until the wall's share makes up its deficit, behind the wall face (the dam break at
a/dx = 20: 14 particles behind the floor; the slope's film: dozens a step).  In the
continuum the wall's condition is kinematic, u.n = 0, whatever the fluid's pressure; so it
is stated apart from the density.

The constraint.  The wall's share of particle a's density,

    rho_w(r_a) = sum_{b in walls} m_b W(r_a - r_b),

may not exceed what it is at r'_a, the point r_a moved out along the normal of every wall
face closer than ``contact`` (the case: d / 2, where a lattice's first row sits):

    C_a = (rho_w(r_a) - rho_w(r'_a)) / rho0_a <= 0.

On a straight wall rho_w is a function of the distance to the face alone (0.33 rho0 at
d / 2, 0.41 at d / 4, 0.50 at the face), so C_a <= 0 says "no closer than ``contact`` to
the face"; the kernel form carries the same statement smoothly round corners (where r' is
moved out of both faces, and a particle in the corner is not pushed) and the ends of faces.

How it is solved.  Inside the density correction, before each evaluation of the densities
(so that the loop ends with both constraints met): one Newton step on each violated C_a,

    dr_a = - C_a rho0_a grad rho_w(r_a) / |grad rho_w(r_a)|^2,

the projection of position-based methods (Macklin & Mueller 2013 treat solid contact the
same way).  A step of the correction turns displacements into velocities (seed eq. 9), so
the contact removes the velocity into the wall: an inelastic impact, as an incompressible
fluid has on a rigid wall.  Its impulse is the wall's contact force times dt; the loop
returns it (sum m_a dr_a / dt [kg m-1 s-1 per step]) and how many particles it moved, so
every result carries the momentum the walls took this way.
"""
import math

from numba import prange

from .compiled import compiled
from .kernels import SIGMA_2D, m4_shape, m4_slope
from ..interface import FLUID


@compiled()
def _moved_out(x, y, faces, contact, depth):
    """r' of the module notes: (x, y) moved out to ``contact`` [m] from every face it is
    closer to (faces: (F, 6) start x, y, end x, y, unit normal into the fluid; a face
    counts where the point projects inside it and lies at most ``depth`` behind it)."""
    px = x
    py = y
    for f in range(faces.shape[0]):
        x0 = faces[f, 0]
        y0 = faces[f, 1]
        tx = faces[f, 2] - x0
        ty = faces[f, 3] - y0
        s = ((x - x0) * tx + (y - y0) * ty) / (tx * tx + ty * ty)
        if s <= 0.0 or s >= 1.0:
            continue
        dist = (x - x0) * faces[f, 4] + (y - y0) * faces[f, 5]
        if -depth < dist < contact:
            px += (contact - dist) * faces[f, 4]
            py += (contact - dist) * faces[f, 5]
    return px, py


@compiled()
def _violation(i, pos, mass, kind, rho0, start, index, hk, faces, contact, depth):
    """(C_i, grad rho_w(r_i) x, y [kg m-4]) of fluid row i; C_i = 0 (and no gradient) where
    r'_i = r_i."""
    xi = pos[i, 0]
    yi = pos[i, 1]
    qx, qy = _moved_out(xi, yi, faces, contact, depth)
    if qx == xi and qy == yi:
        return 0.0, 0.0, 0.0
    inv_h = 1.0 / hk
    sw = 0.0     # rho_w(r) h_k^2 / sigma
    sq = 0.0     # rho_w(r') h_k^2 / sigma
    gx = 0.0     # grad rho_w(r) h_k^3 / sigma
    gy = 0.0
    for k in range(start[i], start[i + 1]):
        j = index[k]
        if kind[j] == FLUID:
            continue
        dx = xi - pos[j, 0]
        dy = yi - pos[j, 1]
        r = math.sqrt(dx * dx + dy * dy)
        sw += mass[j] * m4_shape(r * inv_h)
        if r > 0.0:
            g = mass[j] * m4_slope(r * inv_h) / r
            gx += g * dx
            gy += g * dy
        ex = qx - pos[j, 0]
        ey = qy - pos[j, 1]
        sq += mass[j] * m4_shape(math.sqrt(ex * ex + ey * ey) * inv_h)
    cdw = SIGMA_2D / (hk * hk * hk)
    return SIGMA_2D / (hk * hk) * (sw - sq) / rho0[i], cdw * gx, cdw * gy


@compiled(parallel=True)
def project_wall_contact(pos, mass, kind, rho0, rows, start, index, hk, faces, contact, depth, tol):
    """One Newton step on every violated contact constraint C_a > 0 (module notes) of the
    rows given (fluid rows; their neighbour lists hold the walls near them).

    Moves ``pos`` in place.  Returns (largest C_a found, particles with C_a > tol,
    sum of m_a dr_a x, y [kg], particles moved)."""
    cmax = 0.0
    over = 0
    jx = 0.0
    jy = 0.0
    moved = 0
    for a in prange(rows.shape[0]):
        i = rows[a]
        c, gx, gy = _violation(i, pos, mass, kind, rho0, start, index, hk, faces, contact, depth)
        g2 = gx * gx + gy * gy
        if c <= 0.0 or g2 <= 0.0:
            continue
        cmax = max(cmax, c)
        if c > tol:
            over += 1
        f = -c * rho0[i] / g2
        ddx = f * gx
        ddy = f * gy
        pos[i, 0] += ddx
        pos[i, 1] += ddy
        jx += mass[i] * ddx
        jy += mass[i] * ddy
        moved += 1
    return cmax, over, jx, jy, moved


@compiled(parallel=True)
def contact_acceleration(pos, mass, kind, rho0, rows, start, index, hk, faces, contact, depth, c2, acc):
    """The same constraint as a penalty for an explicit (weakly compressible) scheme: the
    wall's contact pressure is that of the equation of state at the compression C_a,
    p_c = c^2 rho0 C_a, and acts along the wall's density gradient,

        a_a += - c^2 C_a grad rho_w(r_a) / rho0_a,

    the force of the energy sum_a m_a c^2 C_a^2 / 2 (elastic: the scheme's own viscosity and
    diffusion damp it; its stiffness is the equation of state's, so it sets no time step of its
    own).  ``c2`` = c^2 [m2 s-2].  Adds to ``acc``; returns (largest C_a, particles pushed,
    sum of m_a a_a x, y [N m-1])."""
    cmax = 0.0
    fx = 0.0
    fy = 0.0
    pushed = 0
    for a in prange(rows.shape[0]):
        i = rows[a]
        c, gx, gy = _violation(i, pos, mass, kind, rho0, start, index, hk, faces, contact, depth)
        if c <= 0.0:
            continue
        cmax = max(cmax, c)
        f = -c2 * c / rho0[i]
        acc[i, 0] += f * gx
        acc[i, 1] += f * gy
        fx += mass[i] * f * gx
        fy += mass[i] * f * gy
        pushed += 1
    return cmax, pushed, fx, fy
