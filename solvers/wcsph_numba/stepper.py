"""The time-step loop of ``wcsph-numba``, compiled: weakly compressible SPH.

Equations (all pieces in ``sphbench.solvers.common``):

* momentum: dv_a/dt = - sum_b m_b (p_a/rho_a^2 + p_b/rho_b^2) grad_a W_ab
  + Morris viscous term + g(t)                    (``pressure_gradient``, ``viscosity``, ``gravity``)
* continuity: drho_a/dt = sum_b m_b v_ab . grad_a W_ab + delta-SPH diffusion
                                                  (``continuity``, ``density_diffusion``)
* Tait equation of state p(rho) with an artificial sound speed c0   (``equation_of_state``)
* walls: fixed particles with the pressure extrapolated from the fluid, with the
  hydrostatic term (Adami et al. 2012), and the Tait density of that pressure (``walls``).

Time integration: the symplectic (position-Verlet) scheme of Leimkuhler et al.
(1996) as used in SPHysics/DualSPHysics (Gomez-Gesteira et al. 2012), second
order, two evaluations of the rates per step:

    predictor:  r' = r + dt/2 v,  v' = v + dt/2 a(r, v, rho),  rho' = rho + dt/2 D(r, v, rho)
    corrector:  v1 = v + dt a(r', v', rho'),  rho1 = rho + dt D(r', v', rho'),  r1 = r' + dt/2 v1

The time step adapts at the start of every step (Monaghan 1992; Morris et al. 1997):

    dt = min(C_cfl h / (c0 + |v|max),  C_visc h^2 / nu,  C_force sqrt(h / |a|max),  dt_max)

with C_cfl = 0.25, C_visc = 0.125, C_force = 0.25 (h = the kernel scale h_k) and is then
shortened so that the loop lands exactly on ``t_end`` (the next output time): a step
that would overshoot it ends on it, and one that would leave a sliver shorter than a
step is split into two equal halves.

``advance`` returns a status: 0 reached t_end, 1 non-finite values,
3 a fluid particle left the domain bounds, 4 the time step collapsed.
"""
import math

import numpy as np
from numba import njit, prange

from ..common.density_diffusion import renormalised_density_gradient
from ..common.equation_of_state import TAIT_GAMMA, tait_density, tait_pressure
from ..common.gravity import gravity_factor
from ..common.neighbours import refresh_neighbour_list
from ..common.surface_tension import laplace_acceleration, remove_net_force, surface_curvature_field
from ..common.step_checks import STATUS_LEFT_DOMAIN, STATUS_NONFINITE, STATUS_OK, fluid_stats
from ..common.walls import extrapolate_wall_pressure, keep_off_wall_faces, stop_velocity_into_walls
from ..interface import FLUID
from .pair_rates import pair_rates

STATUS_DT_COLLAPSED = 4

C_CFL = 0.25
C_VISCOUS = 0.125
C_FORCE = 0.25

#: codes of the criterion that set a step's dt (``d_binding``)
DT_CFL = 0
DT_VISCOUS = 1
DT_FORCE = 2
DT_MAX = 3
DT_OUTPUT = 4
DT_CAPILLARY = 5
DT_CRITERIA = ("cfl", "viscous", "force", "case_dt", "output_time", "capillary")

DIFFUSION_OFF = 0
DIFFUSION_MOLTENI = 1
DIFFUSION_ANTUONO = 2


@njit(cache=True)
def rates(pos, vel, mass, kind, rho0, b, mu, rho, p, start, index, hk, gx, gy, viscous,
          diffusion, delta, c0, grad_mode, pressure_scale, ones, grad, acc, drho, tension, gamma, balance,
          st_threshold, fit_radius, smoothing, st_flags, st_normal, kappa, fit_status, st_length, st_acc):
    """acc (N, 2) [m s-2] and drho (N,) [kg m-3 s-1] of fluid rows at the state (pos, vel, rho).

    Fills ``p`` (fluid: Tait; walls: extrapolated) and the wall rows of ``rho``
    (Tait density of the wall pressure).  With ``tension``, adds the Laplace-pressure
    force of ``common.surface_tension`` on the surface layer: gamma [N/m] per particle,
    whether to remove the fit's net force (``balance``), the surface threshold and circle-fit radius [m], smoothing passes, and
    work arrays (flags, normals, curvature, fit status, surface length, acceleration).  Returns max |acc|
    over fluid rows."""
    n = pos.shape[0]
    tait_pressure(rho, rho0, b, kind, TAIT_GAMMA, p)
    extrapolate_wall_pressure(pos, kind, p, rho, ones, start, index, hk, gx, gy, p)
    tait_density(p, rho0, b, kind, TAIT_GAMMA, rho)
    use_gradient = diffusion == DIFFUSION_ANTUONO
    if use_gradient:
        renormalised_density_gradient(pos, mass, rho, kind, start, index, hk, grad)
    pair_rates(pos, vel, mass, kind, p, rho, mu, start, index, hk, grad_mode, pressure_scale, viscous,
               delta * hk * c0 if diffusion != DIFFUSION_OFF else 0.0, grad, use_gradient, acc, drho)
    if tension:
        surface_curvature_field(pos, kind, start, index, hk, st_threshold, fit_radius, smoothing,
                                st_flags, st_normal, kappa, fit_status, st_length)
        laplace_acceleration(kind, st_flags, st_normal, kappa, st_length, gamma, mass, st_acc)
        if balance:
            remove_net_force(kind, st_flags, mass, st_acc)
    amax = 0.0
    for i in range(n):
        if kind[i] == FLUID:
            acc[i, 0] += gx
            acc[i, 1] += gy
            if tension:
                acc[i, 0] += st_acc[i, 0]
                acc[i, 1] += st_acc[i, 1]
            amax = max(amax, math.sqrt(acc[i, 0] * acc[i, 0] + acc[i, 1] * acc[i, 1]))
    return amax


@njit(cache=True)
def stable_dt(hk, c0, vmax, nu_max, amax, dt_max, dt_capillary):
    """(dt, criterion code): the smallest of the CFL, viscous, force, capillary and maximum steps."""
    dt = C_CFL * hk / (c0 + vmax)
    code = DT_CFL
    if nu_max > 0.0:
        dv = C_VISCOUS * hk * hk / nu_max
        if dv < dt:
            dt = dv
            code = DT_VISCOUS
    if amax > 0.0:
        df = C_FORCE * math.sqrt(hk / amax)
        if df < dt:
            dt = df
            code = DT_FORCE
    if dt_capillary < dt:
        dt = dt_capillary
        code = DT_CAPILLARY
    if dt_max < dt:
        dt = dt_max
        code = DT_MAX
    return dt, code


@njit(cache=True, parallel=True)
def _predict(pos, vel, rho, acc, drho, pos0, vel0, rho0_step, kind, half):
    for i in prange(pos.shape[0]):
        if kind[i] == FLUID:
            pos0[i, 0] = pos[i, 0]
            pos0[i, 1] = pos[i, 1]
            vel0[i, 0] = vel[i, 0]
            vel0[i, 1] = vel[i, 1]
            rho0_step[i] = rho[i]
            pos[i, 0] += half * vel[i, 0]
            pos[i, 1] += half * vel[i, 1]
            vel[i, 0] += half * acc[i, 0]
            vel[i, 1] += half * acc[i, 1]
            rho[i] += half * drho[i]


@njit(cache=True, parallel=True)
def _correct(pos, vel, rho, acc, drho, vel0, rho0_step, kind, dt):
    """v1 = v0 + dt a',  rho1 = rho0 + dt D',  r1 = r' + dt/2 v1 (``pos`` holds r')."""
    for i in prange(pos.shape[0]):
        if kind[i] == FLUID:
            vel[i, 0] = vel0[i, 0] + dt * acc[i, 0]
            vel[i, 1] = vel0[i, 1] + dt * acc[i, 1]
            rho[i] = rho0_step[i] + dt * drho[i]
            pos[i, 0] += 0.5 * dt * vel[i, 0]
            pos[i, 1] += 0.5 * dt * vel[i, 1]


@njit(cache=True)
def advance(pos, vel, mass, kind, rho0, b, mu, rho, p, pos_ref, start, index,
            t, t_end, step, dt_max, dt_min, gx, gy, gravity_ramp, hk, skin, c0, nu_max, viscous,
            diffusion, delta, grad_mode, pressure_scale, tension, gamma, balance, st_threshold, fit_radius, smoothing,
            st_flags, st_normal, kappa, fit_status, st_length, st_acc, dt_capillary, faces, clearance, wall_depth, bounds,
            d_time, d_dt, d_binding, d_ke, d_vmax, d_guard, d_err):
    """Advance from time ``t`` (step number ``step``) to ``t_end`` exactly.

    Diagnostics of step k go into d_*[k]; the arrays must be long enough (the caller
    sizes them from the smallest possible dt and grows them between calls).
    Returns (status, t, step, start, index, n_rebuilds)."""
    n = pos.shape[0]
    pos0 = np.empty_like(pos)
    pos_guard = np.empty_like(pos)
    vel0 = np.empty_like(vel)
    rho_step = np.empty(n)
    acc = np.zeros_like(vel)
    grad = np.zeros_like(pos)
    drho = np.zeros(n)
    ones = np.ones(n)
    support = 2.0 * hk
    n_rebuilds = 0
    status = STATUS_OK
    k = step
    ke, vmax, finite, inside = fluid_stats(pos, vel, mass, kind, bounds)
    while t < t_end and k < d_time.shape[0]:
        gf = gravity_factor(t, gravity_ramp)
        amax = rates(pos, vel, mass, kind, rho0, b, mu, rho, p, start, index, hk, gf * gx, gf * gy,
                     viscous, diffusion, delta, c0, grad_mode, pressure_scale, ones, grad, acc, drho, tension, gamma, balance,
                     st_threshold, fit_radius, smoothing, st_flags, st_normal, kappa, fit_status, st_length, st_acc)
        dt, code = stable_dt(hk, c0, vmax, nu_max, amax, dt_max, dt_capillary)
        remaining = t_end - t
        if dt >= remaining * (1.0 - 1e-9):
            dt = remaining
            code = DT_OUTPUT
        elif 2.0 * dt > remaining:
            dt = 0.5 * remaining
            code = DT_OUTPUT
        if dt < dt_min:
            status = STATUS_DT_COLLAPSED
            break
        # predictor: half a step
        _predict(pos, vel, rho, acc, drho, pos0, vel0, rho_step, kind, 0.5 * dt)
        status, rebuilt, start, index = refresh_neighbour_list(pos, kind, pos_ref, start, index, support, skin, bounds)
        n_rebuilds += rebuilt
        if status != STATUS_OK:
            break
        gf = gravity_factor(t + 0.5 * dt, gravity_ramp)
        rates(pos, vel, mass, kind, rho0, b, mu, rho, p, start, index, hk, gf * gx, gf * gy,
              viscous, diffusion, delta, c0, grad_mode, pressure_scale, ones, grad, acc, drho, tension, gamma, balance,
              st_threshold, fit_radius, smoothing, st_flags, st_normal, kappa, fit_status, st_length, st_acc)
        # corrector: the full step with the mid-step rates
        _correct(pos, vel, rho, acc, drho, vel0, rho_step, kind, dt)
        guarded = 0
        if clearance > 0.0 and faces.shape[0] > 0:
            pos_guard[:, :] = pos
            guarded = keep_off_wall_faces(pos, kind, faces, clearance, wall_depth)
            if guarded > 0:
                stop_velocity_into_walls(pos_guard, pos, vel, kind)
        status, rebuilt, start, index = refresh_neighbour_list(pos, kind, pos_ref, start, index, support, skin, bounds)
        n_rebuilds += rebuilt
        t = t_end if code == DT_OUTPUT and dt == remaining else t + dt
        ke, vmax, finite, inside = fluid_stats(pos, vel, mass, kind, bounds)
        emax = 0.0
        for i in range(n):
            if kind[i] == FLUID:
                emax = max(emax, abs(rho[i] / rho0[i] - 1.0))
        d_time[k] = t
        d_dt[k] = dt
        d_binding[k] = code
        d_ke[k] = ke
        d_vmax[k] = vmax
        d_guard[k] = guarded
        d_err[k] = emax
        k += 1
        if status != STATUS_OK:
            break
        if not finite:
            status = STATUS_NONFINITE
            break
        if not inside:
            status = STATUS_LEFT_DOMAIN
            break
    return status, t, k, start, index, n_rebuilds
