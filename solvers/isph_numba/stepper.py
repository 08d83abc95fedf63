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
   (``integrator = 1``; it is 4th-order accurate for these terms, which are
   linear in v, and its stability interval on the negative real axis is
   [-2.785, 0] instead of forward Euler's [-2, 0], which is what lets the
   seed run close to the viscous limit), or by forward Euler (``integrator = 0``);
2. inertial move, eq. (5): r* = r + v dt;
3. free-surface detection at r*, eq. (10);
4. density homogenisation, eqs. (6)-(8) (``density_correction``);
5. velocity from displacement, eq. (9): v = (r^n - r^(n-1)) / dt.

The neighbour list is built with a skin and rebuilt only when some particle
has moved more than half the skin since the last build.  All work arrays are
allocated once per call, none inside the step loop.

``advance`` returns a status: 0 reached t_end, 1 non-finite values,
2 correction loop hit its cap, 3 a fluid particle left the domain bounds.
"""
import numpy as np
from numba import njit, prange

from ..common.density import summation_density
from ..common.free_surface import centroid_offset, flag_surface
from ..common.gravity import gravity_factor
from ..common.neighbours import refresh_neighbour_list
from ..common.step_checks import STATUS_LEFT_DOMAIN, STATUS_NONFINITE, STATUS_OK, fluid_stats
from ..common.viscosity import viscous_acceleration
from ..common.surface_tension import (kernel_gradient_acceleration, laplace_acceleration, remove_net_force,
                                     surface_chain, surface_curvature_field, surface_energy_acceleration,
                                     surface_layer)
from ..common.walls import keep_off_wall_faces
from ..interface import FLUID
from .density_correction import correct_density, relax_deficit

RK_STAGES = np.array([0.25, 1.0 / 3.0, 0.5, 1.0])

STATUS_NOT_CONVERGED = 2    # besides step_checks' STATUS_OK, STATUS_NONFINITE, STATUS_LEFT_DOMAIN


@njit(cache=True, parallel=True)
def _explicit_update(vel, v0, acc, kind, dt, a, gx, gy, has_ext, ext):
    """v = v0 + a dt (g + acc [+ ext]); ``ext`` (surface tension) is read only when on."""
    for i in prange(vel.shape[0]):
        if kind[i] == FLUID:
            ax = gx + acc[i, 0]
            ay = gy + acc[i, 1]
            if has_ext:
                ax += ext[i, 0]
                ay += ext[i, 1]
            vel[i, 0] = v0[i, 0] + a * dt * ax
            vel[i, 1] = v0[i, 1] + a * dt * ay


@njit(cache=True, parallel=True)
def _move(pos, pos_old, vel, kind, dt):
    for i in prange(pos.shape[0]):
        pos_old[i, 0] = pos[i, 0]
        pos_old[i, 1] = pos[i, 1]
        if kind[i] == FLUID:
            pos[i, 0] += vel[i, 0] * dt
            pos[i, 1] += vel[i, 1] * dt


@njit(cache=True, parallel=True)
def _velocity_from_displacement(pos, pos_old, vel, kind, dt):
    for i in prange(pos.shape[0]):
        if kind[i] == FLUID:
            vel[i, 0] = (pos[i, 0] - pos_old[i, 0]) / dt
            vel[i, 1] = (pos[i, 1] - pos_old[i, 1]) / dt


@njit(cache=True)
def advance(pos, vel, mass, kind, rho0, mu, rho, deficit, pressure, surf, pos_ref, start, index,
            step, step_end, dt, gx, gy, gravity_ramp, hk, skin, alpha, tol, min_iter, max_iter,
            one_sided, surface_mode, use_deficit, surface_threshold, integrator, av_alpha, av_c, viscous,
            grad_mode, wall_gravity, rate_limit, faces, clearance, wall_depth, bounds, d_time, d_dt, d_iter, d_err, d_ke, d_vmax, d_guard,
            tension, gamma, st_threshold, fit_radius, smoothing, balance, cap_mode, st_flags, st_normal, kappa, fit_status, st_length, st_acc,
            st_side, chain_ends, support_normal):
    """Advance from step number ``step`` to ``step_end`` (t = step * dt exactly:
    the time step is fixed, and output times are whole numbers of steps, because
    eq. (9) divides the correction displacement by dt and a sliver of a step
    would turn it into an enormous velocity).

    Returns (status, step, start, index, n_rebuilds).
    """
    n = pos.shape[0]
    v0 = np.empty_like(vel)
    acc = np.zeros_like(vel)
    pos_old = np.empty_like(pos)
    err = np.zeros(n)
    werr = np.zeros(n)
    pe = np.zeros(n)
    target = np.zeros(n)
    offset = np.zeros(n)
    support = 2.0 * hk
    n_rebuilds = 0
    k = step
    status = STATUS_OK
    h = dt
    while k < step_end:
        t = k * dt
        status, rebuilt, start, index = refresh_neighbour_list(pos, kind, pos_ref, start, index, support, skin, bounds)
        n_rebuilds += rebuilt
        if status != STATUS_OK:
            break
        gf = gravity_factor(t, gravity_ramp)
        # 0. surface tension (when on): Laplace pressure of the surface layer at the
        #    positions at the start of the step, an external force like gravity
        if tension:
            if cap_mode == 2:    # the layer and its normals only: the fit is not needed for the force
                surface_layer(pos, kind, start, index, hk, st_threshold, st_flags, st_normal)
                surface_chain(pos, kind, st_flags, st_normal, start, index, hk, st_side)
                surface_energy_acceleration(pos, kind, st_flags, st_side, start, index, gamma, mass, hk, chain_ends, support_normal,
                                            st_acc)
            else:
                surface_curvature_field(pos, kind, start, index, hk, st_threshold, fit_radius, smoothing,
                                        st_flags, st_normal, kappa, fit_status, st_length)
            if cap_mode == 0:
                laplace_acceleration(kind, st_flags, st_normal, kappa, st_length, gamma, mass, st_acc)
            elif cap_mode == 1:
                kernel_gradient_acceleration(pos, kind, st_flags, kappa, gamma, mass, rho, start, index, hk,
                                             grad_mode, st_acc)
            if balance:
                remove_net_force(kind, st_flags, mass, st_acc)
        # 1. explicit terms
        if viscous or av_alpha > 0.0:
            v0[:, :] = vel
            stages = RK_STAGES if integrator == 1 else RK_STAGES[3:]
            for a in stages:
                viscous_acceleration(pos, vel, mass, rho, mu, kind, start, index, hk,
                                     av_alpha, av_c, acc)
                _explicit_update(vel, v0, acc, kind, h, a, gf * gx, gf * gy, tension, st_acc)
        else:
            acc[:, :] = 0.0
            v0[:, :] = vel
            _explicit_update(vel, v0, acc, kind, h, 1.0, gf * gx, gf * gy, tension, st_acc)
        # 2. inertial move
        _move(pos, pos_old, vel, kind, h)
        status, rebuilt, start, index = refresh_neighbour_list(pos, kind, pos_ref, start, index, support, skin, bounds)
        n_rebuilds += rebuilt
        if status != STATUS_OK:
            break
        # 3. free surface (only when the correction uses the flags; otherwise the
        #    flags are computed for the output frames alone)
        if surface_mode != 2:
            centroid_offset(pos, kind, start, index, hk, offset)
            flag_surface(offset, kind, surface_threshold, surf)
        # 4. density homogenisation
        gwx = gf * gx if wall_gravity else 0.0
        gwy = gf * gy if wall_gravity else 0.0
        it, emax, ok = correct_density(pos, mass, kind, rho0, rho, deficit, surf, start, index, hk,
                                       alpha, h, tol, min_iter, max_iter, one_sided,
                                       surface_mode, grad_mode, gwx, gwy, rate_limit, target, err, werr, pe, acc, pressure)
        if use_deficit:
            if surface_mode == 2:
                # rho already holds summation + deficit at the final positions
                for i in range(n):
                    err[i] = rho[i] - deficit[i]
            else:
                summation_density(pos, mass, kind, start, index, hk, err)
            relax_deficit(err, rho0, kind, tol, deficit)
        # 4b. optional safety net: no fluid particle behind a wall face
        guarded = 0
        if clearance > 0.0 and faces.shape[0] > 0:
            guarded = keep_off_wall_faces(pos, kind, faces, clearance, wall_depth)
        # 5. velocity from displacement
        _velocity_from_displacement(pos, pos_old, vel, kind, h)
        t = (k + 1) * dt
        ke, vmax, finite, inside = fluid_stats(pos, vel, mass, kind, bounds)
        d_time[k] = t
        d_dt[k] = h
        d_iter[k] = it
        d_err[k] = emax
        d_ke[k] = ke
        d_vmax[k] = vmax
        d_guard[k] = guarded
        k += 1
        if not finite:
            status = STATUS_NONFINITE
            break
        if not ok:
            status = STATUS_NOT_CONVERGED
            break
        if not inside:
            status = STATUS_LEFT_DOMAIN
            break
    return status, k, start, index, n_rebuilds
