"""Fixed wall particles: values they lend to the fluid next to them.

Walls are several layers of fixed particles (enough for full kernel support).
Their pressure is extrapolated from the fluid as in Adami, Hu & Adams (2012),
eq. (27) with the wall at rest:

    p_w = ( sum_f p_f W_wf + g . sum_f rho_f (r_w - r_f) W_wf ) / sum_f W_wf

(the second term continues the hydrostatic gradient into the wall; pass
g = 0 for a plain kernel-weighted mean).  A wall with no fluid neighbour gets 0.
"""
import math

from numba import prange

from ..interface import FLUID
from .compiled import compiled
from .kernels import PAIR_SUM, m4_shape


@compiled(parallel=True, fastmath=PAIR_SUM)
def extrapolate_wall_pressure(pos, kind, p, rho, rho_scale, rows, start, index, hk, gx, gy, out):
    """Writes p_w into the rows given (wall rows: ``neighbours.wall_rows``, the walls with a
    fluid neighbour), from their fluid neighbours (a wall list holds fluid only, but a
    particle that froze keeps its list until the next rebuild).  The gravity term uses
    rho_f / rho_scale_f: pass ones for a pressure [Pa]; the density correction passes rho0
    to extrapolate a relative density error instead.  Other rows of ``out`` are not written."""
    inv_h = 1.0 / hk
    for a in prange(rows.shape[0]):
        i = rows[a]
        sw = 0.0
        sp = 0.0
        for k in range(start[i], start[i + 1]):     # branch-free (see ``density``)
            j = index[k]
            dx = pos[i, 0] - pos[j, 0]
            dy = pos[i, 1] - pos[j, 1]
            w = m4_shape(math.sqrt(dx * dx + dy * dy) * inv_h)
            w = w if kind[j] == FLUID else 0.0
            sw += w
            sp += (p[j] + rho[j] / rho_scale[j] * (gx * dx + gy * dy)) * w
        out[i] = sp / sw if sw > 0.0 else 0.0


@compiled(parallel=True)
def keep_off_wall_faces(pos, rows, faces, clearance, depth):
    """Safety net against wall penetration (off by default in both backends since the
    wall-contact constraint, ``common.wall_contact``, holds the fluid): a fluid particle closer than
    ``clearance`` [m] to a wall face (or behind it, up to ``depth`` inside the
    wall) is moved along the face normal back to ``clearance``.

    ``faces`` is (F, 6): start x, y, end x, y, unit normal into the fluid.  The
    caller runs this before taking the velocity from the displacement, so the
    velocity stays consistent with the position.  Returns how many particles
    were moved: a diagnostic of how often the kernel-based wall alone let a
    particle through.
    """
    moved = 0
    for a in prange(rows.shape[0]):
        i = rows[a]
        for f in range(faces.shape[0]):
            x0 = faces[f, 0]
            y0 = faces[f, 1]
            tx = faces[f, 2] - x0
            ty = faces[f, 3] - y0
            nx = faces[f, 4]
            ny = faces[f, 5]
            rx = pos[i, 0] - x0
            ry = pos[i, 1] - y0
            s = (rx * tx + ry * ty) / (tx * tx + ty * ty)
            if s <= 0.0 or s >= 1.0:
                continue
            dist = rx * nx + ry * ny
            if -depth < dist < clearance:
                pos[i, 0] += (clearance - dist) * nx
                pos[i, 1] += (clearance - dist) * ny
                moved += 1
    return moved


@compiled()
def stop_velocity_into_walls(pos_before, pos, vel, rows):
    """After :func:`keep_off_wall_faces` (``pos_before``: the positions before it): a
    particle it moved loses the part of its velocity pointing back into the wall (along
    minus its displacement), so that a backend that integrates velocities (not one that
    takes them from displacements) does not keep driving it into the wall, and its
    continuity density does not grow against a wall it cannot reach."""
    for a in range(rows.shape[0]):
        i = rows[a]
        dx = pos[i, 0] - pos_before[i, 0]
        dy = pos[i, 1] - pos_before[i, 1]
        s = math.sqrt(dx * dx + dy * dy)
        if s > 0.0:
            nx = dx / s
            ny = dy / s
            vn = vel[i, 0] * nx + vel[i, 1] * ny
            if vn < 0.0:
                vel[i, 0] -= vn * nx
                vel[i, 1] -= vn * ny
