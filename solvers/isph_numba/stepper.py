"""The time-step loop of ``isph-numba``, compiled: seed section 2.5 / Fig. 1.

One step of length dt (positions r, velocities v at t^(n-1)):

0. surface tension, when on (``common.surface_tension``): the Laplace
   pressure of the surface layer at the start of the step, as a force held
   fixed through the stage loop (like gravity); the seed evaluates it in its
   free-surface step, after the correction, which acts on the next step's
   velocity all the same;
1. explicit terms (gravity, surface tension, Morris viscosity, optional artificial viscosity)
   advance v with positions frozen, by the Jameson-Baker four-stage
   Runge-Kutta scheme  v^(k) = v^(0) + a_k dt F(v^(k-1)),  a_k = 1/4, 1/3, 1/2, 1
   (``StepSettings.stages`` = 4; it is 4th-order accurate for these terms, which are
   linear in v, and its stability interval on the negative real axis is
   [-2.785, 0] instead of forward Euler's [-2, 0], which is what lets the
   seed run close to the viscous limit), by its last two stages (1/2, 1: second
   order, two passes), or by forward Euler (one pass); the backend chooses (option
   ``time_integrator``, ``variants.py`` for the measured reasons);
2. inertial move, eq. (5): r* = r + v dt;
3. free-surface detection at r*, eq. (10);
4. density homogenisation, eqs. (6)-(8) (``density_correction``), with the walls'
   contact constraint (``common.wall_contact``) solved in the same loop;
4b. the optional safety net (``walls.keep_off_wall_faces``; off by default);
5. velocity from displacement, eq. (9): v = (r^n - r^(n-1)) / dt;
6. optional particle shifting (``common.particle_shifting``), after the velocity is taken.

The neighbour list (``common.neighbours.NeighbourList``) is built with a skin
and rebuilt only when some particle has moved more than half the skin since
the last build; the pair loops run over its fluid rows and its wall rows (the
walls with a fluid neighbour), so static walls away from the fluid cost
nothing.  All work arrays are allocated once per call, none inside the step
loop.  Each phase's wall time is summed into ``StepLog.phase_ns``.

``advance`` returns a status: 0 reached t_end, 1 non-finite values,
2 correction loop hit its cap, 3 a fluid particle left the domain bounds.
"""
import math

import numpy as np
from numba import prange

from ..common.clock import now_ns
from ..common.compiled import compiled
from ..common.density import summation_density
from ..common.free_surface import centroid_offset, flag_surface
from ..common.gravity import gravity_factor
from ..common.neighbours import refresh
from ..common.particle_shifting import shift_particles
from ..common.step_checks import STATUS_LEFT_DOMAIN, STATUS_NONFINITE, STATUS_OK
from ..common.viscosity import viscous_acceleration
from ..common.surface_tension import capillary_acceleration
from ..common.walls import keep_off_wall_faces
from .density_correction import correct_density, relax_deficit
from .state import PHASE_CORRECTION, PHASE_EXPLICIT, PHASE_NEIGHBOURS, PHASE_SURFACE, PHASE_UPDATE

RK_STAGES = np.array([0.25, 1.0 / 3.0, 0.5, 1.0])

STATUS_NOT_CONVERGED = 2    # besides step_checks' STATUS_OK, STATUS_NONFINITE, STATUS_LEFT_DOMAIN


@compiled(parallel=True)
def _explicit_update(vel, v0, acc, dt, a, gx, gy, has_ext, ext, first, last, pos, pos_old, fluid):
    """One stage on the fluid rows: v = v0 + a dt (g + acc [+ ext]) (``ext``, surface tension,
    read only when on).  The first stage saves v0 (unless it is also the last: Euler);
    the last one also makes the inertial move of eq. (5), r_old = r, r += v dt."""
    for b in prange(fluid.shape[0]):
        i = fluid[b]
        ax = gx + acc[i, 0]
        ay = gy + acc[i, 1]
        if has_ext:
            ax += ext[i, 0]
            ay += ext[i, 1]
        if first:
            if not last:
                v0[i, 0] = vel[i, 0]
                v0[i, 1] = vel[i, 1]
            ux = vel[i, 0] + a * dt * ax
            uy = vel[i, 1] + a * dt * ay
        else:
            ux = v0[i, 0] + a * dt * ax
            uy = v0[i, 1] + a * dt * ay
        vel[i, 0] = ux
        vel[i, 1] = uy
        if last:
            pos_old[i, 0] = pos[i, 0]
            pos_old[i, 1] = pos[i, 1]
            pos[i, 0] += ux * dt
            pos[i, 1] += uy * dt


@compiled(parallel=True)
def _finish_step(pos, pos_old, vel, mass, dt, bounds, fluid):
    """Velocity from displacement, eq. (9), v = (r^n - r^(n-1)) / dt, on the fluid rows, and
    the step's checks: (kinetic energy [J m-1], largest speed [m s-1], all finite, all
    inside the bounds)."""
    ke = 0.0
    vmax = 0.0
    bad = 0
    out = 0
    for b in prange(fluid.shape[0]):
        i = fluid[b]
        u = (pos[i, 0] - pos_old[i, 0]) / dt
        v = (pos[i, 1] - pos_old[i, 1]) / dt
        vel[i, 0] = u
        vel[i, 1] = v
        s2 = u * u + v * v
        if math.isfinite(s2) and math.isfinite(pos[i, 0]) and math.isfinite(pos[i, 1]):
            ke += 0.5 * mass[i] * s2
            vmax = max(vmax, math.sqrt(s2))
            if not (bounds[0] <= pos[i, 0] <= bounds[1] and bounds[2] <= pos[i, 1] <= bounds[3]):
                out += 1
        else:
            bad += 1
    return ke, vmax, bad == 0, out == 0


def _step_loop(with_capillary: bool):
    """The step loop, compiled with or without the capillary force: ``with_capillary`` is a
    constant of the closure, so numba prunes the dead branch, and a case without surface
    tension neither compiles nor runs the capillary code (a tension-free run on an empty
    numba cache: 69 -> 42 s; a drop: 72 -> 70 s); each loop is cached apart."""

    @compiled()
    def advance(parts, nl, s, cap, log, step, step_end):
        """Advance from step number ``step`` to ``step_end`` (t = step * dt exactly:
        the time step is fixed, and output times are whole numbers of steps, because
        eq. (9) divides the correction displacement by dt and a sliver of a step
        would turn it into an enormous velocity).

        ``parts`` (:class:`~.state.Particles`) is advanced in place; ``nl`` is the
        neighbour list, ``s`` the :class:`~.state.StepSettings`, ``cap`` the
        ``common.surface_tension.Capillary`` work space, ``log`` the :class:`~.state.StepLog`.
        Returns (status, step, nl, n_rebuilds).
        """
        pos = parts.pos
        vel = parts.vel
        kind = parts.kind
        rho = parts.rho
        n = pos.shape[0]
        v0 = np.empty_like(vel)
        acc = np.zeros_like(vel)
        pos_old = np.empty_like(pos)
        err = np.zeros(n)
        werr = np.zeros(n)
        pe = np.zeros(n)
        target = np.zeros(n)
        offset = np.zeros(n)
        contact_log = np.zeros(3)
        shift_grad = np.zeros_like(pos)
        phase = log.phase_ns
        dt = s.dt
        n_rebuilds = 0
        k = step
        status = STATUS_OK
        while k < step_end:
            t = k * dt
            t0 = now_ns()
            status, rebuilt, nl = refresh(nl, pos, kind, s.skin, s.bounds)
            n_rebuilds += rebuilt
            t1 = now_ns()
            phase[PHASE_NEIGHBOURS] += t1 - t0
            if status != STATUS_OK:
                break
            fluid = nl.fluid
            gf = gravity_factor(t, s.gravity_ramp)
            # 0. surface tension (when on): Laplace pressure of the surface layer at the
            #    positions at the start of the step, an external force like gravity
            if with_capillary:
                capillary_acceleration(pos, kind, parts.mass, rho, nl, s.hk, s.grad_mode, cap)
            t2 = now_ns()
            phase[PHASE_SURFACE] += t2 - t1
            # 1. explicit terms, and (with the last stage) 2. the inertial move
            if s.viscous or s.av_alpha > 0.0:
                stages = RK_STAGES[4 - s.stages:]
                for q in range(stages.shape[0]):
                    viscous_acceleration(pos, vel, parts.mass, rho, parts.mu, kind, fluid, nl.start, nl.index, s.hk,
                                         s.av_alpha, s.av_c, acc)
                    _explicit_update(vel, v0, acc, dt, stages[q], gf * s.gx, gf * s.gy, with_capillary, cap.acc,
                                     q == 0, q == stages.shape[0] - 1, pos, pos_old, fluid)
            else:
                acc[:, :] = 0.0
                _explicit_update(vel, v0, acc, dt, 1.0, gf * s.gx, gf * s.gy, with_capillary, cap.acc, True, True, pos,
                                 pos_old, fluid)
            t3 = now_ns()
            phase[PHASE_EXPLICIT] += t3 - t2
            status, rebuilt, nl = refresh(nl, pos, kind, s.skin, s.bounds)
            n_rebuilds += rebuilt
            t4 = now_ns()
            phase[PHASE_NEIGHBOURS] += t4 - t3
            if status != STATUS_OK:
                break
            fluid = nl.fluid
            # 3. free surface (only when the correction uses the flags; otherwise the
            #    flags are computed for the output frames alone)
            if s.surface_mode != 2 or s.shifting > 0.0:
                centroid_offset(pos, fluid, nl.start, nl.index, s.hk, offset)
                flag_surface(offset, kind, s.surface_threshold, parts.surf)
            t5 = now_ns()
            phase[PHASE_SURFACE] += t5 - t4
            # 4. density homogenisation
            gwx = gf * s.gx if s.wall_gravity else 0.0
            gwy = gf * s.gy if s.wall_gravity else 0.0
            it, emax, ok = correct_density(pos, parts.mass, kind, parts.rho0, rho, parts.deficit, parts.surf, nl, s.hk,
                                           s.alpha, dt, s.tol, s.min_iterations, s.max_iterations, s.one_sided,
                                           s.surface_mode, s.grad_mode, gwx, gwy, s.rate_limit, s.faces, s.contact,
                                           s.wall_depth, target, err, werr, pe, acc, parts.pressure, contact_log)
            if s.use_deficit:
                if s.surface_mode == 2:
                    # rho already holds summation + deficit at the final positions
                    relax_deficit(rho, parts.rho0, fluid, s.tol, parts.deficit, True)
                else:
                    summation_density(pos, parts.mass, fluid, nl.start, nl.index, s.hk, err)
                    relax_deficit(err, parts.rho0, fluid, s.tol, parts.deficit, False)
            t6 = now_ns()
            phase[PHASE_CORRECTION] += t6 - t5
            # 4b. optional safety net: no fluid particle behind a wall face
            guarded = 0
            if s.clearance > 0.0 and s.faces.shape[0] > 0:
                guarded = keep_off_wall_faces(pos, fluid, s.faces, s.clearance, s.wall_depth)
            # 5. velocity from displacement
            ke, vmax, finite, inside = _finish_step(pos, pos_old, vel, parts.mass, dt, s.bounds, fluid)
            # 6. optional particle shifting, after the velocity is taken: no momentum, no viscosity
            shift = 0.0
            if s.shifting > 0.0:
                shift = shift_particles(pos, vel, parts.mass, rho, parts.surf, fluid, nl.start, nl.index, s.hk,
                                        s.shifting, dt, shift_grad)
            t = (k + 1) * dt
            log.time[k] = t
            log.dt[k] = dt
            log.iterations[k] = it
            log.max_error[k] = emax
            log.kinetic_energy[k] = ke
            log.max_speed[k] = vmax
            log.guard_moves[k] = guarded
            log.contact_moves[k] = contact_log[2]
            log.contact_impulse_x[k] = contact_log[0] / dt
            log.contact_impulse_y[k] = contact_log[1] / dt
            log.shift_max[k] = shift
            k += 1
            phase[PHASE_UPDATE] += now_ns() - t6
            if not finite:
                status = STATUS_NONFINITE
                break
            if not ok:
                status = STATUS_NOT_CONVERGED
                break
            if not inside:
                status = STATUS_LEFT_DOMAIN
                break
        return status, k, nl, n_rebuilds

    return advance


#: the step loop of a case without surface tension, and of one with it (the backend picks)
advance = _step_loop(False)
advance_capillary = _step_loop(True)
