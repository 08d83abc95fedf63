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

The pair loops run over the neighbour list's fluid and wall rows
(``common.neighbours.NeighbourList``); each phase's wall time is summed into
``StepLog.phase_ns``.

``advance`` returns a status: 0 reached t_end, 1 non-finite values,
3 a fluid particle left the domain bounds, 4 the time step collapsed.
"""
import math

import numpy as np
from numba import prange

from ..common.clock import now_ns
from ..common.compiled import compiled
from ..common.density_diffusion import renormalised_density_gradient
from ..common.equation_of_state import TAIT_GAMMA, tait_density, tait_pressure
from ..common.gravity import gravity_factor
from ..common.neighbours import refresh
from ..common.pressure_gradient import pressure_over_density2
from ..common.step_checks import STATUS_LEFT_DOMAIN, STATUS_NONFINITE, STATUS_OK, fluid_stats
from ..common.surface_tension import capillary_acceleration
from ..common.wall_contact import contact_acceleration
from ..common.walls import extrapolate_wall_pressure, keep_off_wall_faces, stop_velocity_into_walls
from .pair_rates import pair_rates
from .state import PHASE_NEIGHBOURS, PHASE_RATES, PHASE_SURFACE, PHASE_UPDATE

STATUS_DT_COLLAPSED = 4
STATUS_DENSITY_CAP = 5

C_CFL = 0.25
C_VISCOUS = 0.125
C_FORCE = 0.25

#: codes of the criterion that set a step's dt (``StepLog.binding``)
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


def _rates(with_capillary: bool):
    """The rates with or without the capillary force (a closure constant: numba prunes the
    dead branch, so a case without surface tension does not compile the capillary code)."""

    @compiled()
    def rates(parts, nl, s, cap, gx, gy, ones, pr2, grad, acc, drho, cstat, phase):
        """acc (N, 2) [m s-2] and drho (N,) [kg m-3 s-1] of the fluid rows at the state
        (pos, vel, rho).

        Fills ``p`` (fluid: Tait; walls: extrapolated), the wall rows of ``rho`` (Tait
        density of the wall pressure) and ``pr2`` = p / rho^2.  With surface tension on, adds the
        capillary force of ``common.surface_tension`` (``cap``) on the surface layer, and with
        ``s.contact`` > 0 the walls' contact pressure (``common.wall_contact``), whose
        (particles pushed, force x, y [N m-1]) go into ``cstat``.
        Returns max |acc| over the fluid rows."""
        pos = parts.pos
        fluid = nl.fluid
        walls = nl.walls
        t0 = now_ns()
        tait_pressure(parts.rho, parts.rho0, parts.b, fluid, TAIT_GAMMA, parts.p)
        extrapolate_wall_pressure(pos, parts.kind, parts.p, parts.rho, ones, walls, nl.start, nl.index, s.hk, gx, gy, parts.p)
        tait_density(parts.p, parts.rho0, parts.b, walls, TAIT_GAMMA, parts.rho)
        pressure_over_density2(parts.p, parts.rho, fluid, pr2)
        pressure_over_density2(parts.p, parts.rho, walls, pr2)
        use_gradient = s.diffusion == DIFFUSION_ANTUONO
        if use_gradient:
            renormalised_density_gradient(pos, parts.mass, parts.rho, parts.kind, fluid, nl.start, nl.index, s.hk, grad)
        pair_rates(pos, parts.vel, parts.mass, parts.kind, pr2, parts.rho, parts.mu, fluid, nl.start, nl.index,
                   s.hk, s.grad_mode, s.pressure_scale, s.viscous,
                   s.delta * s.hk * s.c0 if s.diffusion != DIFFUSION_OFF else 0.0, grad, use_gradient, acc, drho)
        if s.contact > 0.0:
            _, pushed, fx, fy = contact_acceleration(pos, parts.mass, parts.kind, parts.rho0, fluid, nl.start,
                                                     nl.index, s.hk, s.faces, s.contact, s.wall_depth,
                                                     s.c0 * s.c0, acc)
            cstat[0] = pushed
            cstat[1] = fx
            cstat[2] = fy
        t1 = now_ns()
        phase[PHASE_RATES] += t1 - t0
        if with_capillary:
            capillary_acceleration(pos, parts.kind, parts.mass, parts.rho, nl, s.hk, s.grad_mode, cap)
        t2 = now_ns()
        phase[PHASE_SURFACE] += t2 - t1
        amax = _add_body_forces(acc, gx, gy, with_capillary, cap.acc, fluid)
        phase[PHASE_RATES] += now_ns() - t2
        return amax

    return rates


rates = _rates(False)
rates_capillary = _rates(True)


@compiled(parallel=True)
def _add_body_forces(acc, gx, gy, has_ext, ext, fluid):
    """acc += g (+ ext, the capillary force, when on) on the fluid rows; returns max |acc|."""
    amax = 0.0
    for a in prange(fluid.shape[0]):
        i = fluid[a]
        ax = acc[i, 0] + gx
        ay = acc[i, 1] + gy
        if has_ext:
            ax += ext[i, 0]
            ay += ext[i, 1]
        acc[i, 0] = ax
        acc[i, 1] = ay
        amax = max(amax, math.sqrt(ax * ax + ay * ay))
    return amax


@compiled(parallel=True)
def _max_density_error(rho, rho0, fluid):
    emax = 0.0
    for a in prange(fluid.shape[0]):
        i = fluid[a]
        emax = max(emax, abs(rho[i] / rho0[i] - 1.0))
    return emax


@compiled()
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


@compiled(parallel=True)
def _predict(pos, vel, rho, acc, drho, pos0, vel0, rho_step, fluid, half):
    for a in prange(fluid.shape[0]):
        i = fluid[a]
        pos0[i, 0] = pos[i, 0]
        pos0[i, 1] = pos[i, 1]
        vel0[i, 0] = vel[i, 0]
        vel0[i, 1] = vel[i, 1]
        rho_step[i] = rho[i]
        pos[i, 0] += half * vel[i, 0]
        pos[i, 1] += half * vel[i, 1]
        vel[i, 0] += half * acc[i, 0]
        vel[i, 1] += half * acc[i, 1]
        rho[i] += half * drho[i]


@compiled(parallel=True)
def _correct(pos, vel, rho, acc, drho, vel0, rho_step, fluid, dt):
    """v1 = v0 + dt a',  rho1 = rho0 + dt D',  r1 = r' + dt/2 v1 (``pos`` holds r')."""
    for a in prange(fluid.shape[0]):
        i = fluid[a]
        vel[i, 0] = vel0[i, 0] + dt * acc[i, 0]
        vel[i, 1] = vel0[i, 1] + dt * acc[i, 1]
        rho[i] = rho_step[i] + dt * drho[i]
        pos[i, 0] += 0.5 * dt * vel[i, 0]
        pos[i, 1] += 0.5 * dt * vel[i, 1]


def _step_loop(with_capillary: bool):
    """The step loop with or without the capillary force (as ``_rates``; each cached apart)."""

    @compiled()
    def advance(parts, nl, s, cap, log, t, t_end, step):
        """Advance from time ``t`` (step number ``step``) to ``t_end`` exactly.

        Diagnostics of step k go into ``log``[k]; its arrays must be long enough (the
        caller sizes them from the smallest possible dt and grows them between calls).
        Returns (status, t, step, nl, n_rebuilds)."""
        pos = parts.pos
        vel = parts.vel
        rho = parts.rho
        kind = parts.kind
        n = pos.shape[0]
        pos0 = np.empty_like(pos)
        pos_guard = np.empty_like(pos)
        vel0 = np.empty_like(vel)
        rho_step = np.empty(n)
        acc = np.zeros_like(vel)
        grad = np.zeros_like(pos)
        drho = np.zeros(n)
        ones = np.ones(n)
        pr2 = np.zeros(n)
        cstat = np.zeros(3)
        phase = log.phase_ns
        n_rebuilds = 0
        status = STATUS_OK
        k = step
        ke, vmax, finite, inside = fluid_stats(pos, vel, parts.mass, nl.fluid, s.bounds)
        while t < t_end and k < log.time.shape[0]:
            gf = gravity_factor(t, s.gravity_ramp)
            if with_capillary:
                amax = rates_capillary(parts, nl, s, cap, gf * s.gx, gf * s.gy, ones, pr2, grad, acc, drho, cstat, phase)
            else:
                amax = rates(parts, nl, s, cap, gf * s.gx, gf * s.gy, ones, pr2, grad, acc, drho, cstat, phase)
            t0 = now_ns()
            dt, code = stable_dt(s.hk, s.c0, vmax, s.nu_max, amax, s.dt_max, s.dt_capillary)
            remaining = t_end - t
            if dt >= remaining * (1.0 - 1e-9):
                dt = remaining
                code = DT_OUTPUT
            elif 2.0 * dt > remaining:
                dt = 0.5 * remaining
                code = DT_OUTPUT
            if dt < s.dt_min:
                status = STATUS_DT_COLLAPSED
                break
            # predictor: half a step
            _predict(pos, vel, rho, acc, drho, pos0, vel0, rho_step, nl.fluid, 0.5 * dt)
            t1 = now_ns()
            phase[PHASE_UPDATE] += t1 - t0
            status, rebuilt, nl = refresh(nl, pos, kind, s.skin, s.bounds)
            n_rebuilds += rebuilt
            phase[PHASE_NEIGHBOURS] += now_ns() - t1
            if status != STATUS_OK:
                break
            gf = gravity_factor(t + 0.5 * dt, s.gravity_ramp)
            if with_capillary:
                rates_capillary(parts, nl, s, cap, gf * s.gx, gf * s.gy, ones, pr2, grad, acc, drho, cstat, phase)
            else:
                rates(parts, nl, s, cap, gf * s.gx, gf * s.gy, ones, pr2, grad, acc, drho, cstat, phase)
            t2 = now_ns()
            # corrector: the full step with the mid-step rates
            fluid = nl.fluid
            _correct(pos, vel, rho, acc, drho, vel0, rho_step, fluid, dt)
            guarded = 0
            if s.clearance > 0.0 and s.faces.shape[0] > 0:
                pos_guard[:, :] = pos
                guarded = keep_off_wall_faces(pos, fluid, s.faces, s.clearance, s.wall_depth)
                if guarded > 0:
                    stop_velocity_into_walls(pos_guard, pos, vel, fluid)
            t3 = now_ns()
            phase[PHASE_UPDATE] += t3 - t2
            status, rebuilt, nl = refresh(nl, pos, kind, s.skin, s.bounds)
            n_rebuilds += rebuilt
            t4 = now_ns()
            phase[PHASE_NEIGHBOURS] += t4 - t3
            t = t_end if code == DT_OUTPUT and dt == remaining else t + dt
            ke, vmax, finite, inside = fluid_stats(pos, vel, parts.mass, nl.fluid, s.bounds)
            emax = _max_density_error(rho, parts.rho0, nl.fluid)
            log.time[k] = t
            log.dt[k] = dt
            log.binding[k] = code
            log.kinetic_energy[k] = ke
            log.max_speed[k] = vmax
            log.guard_moves[k] = guarded
            log.contact_pushes[k] = cstat[0]       # the corrector's (mid-step) rates
            log.contact_force_x[k] = cstat[1]
            log.contact_force_y[k] = cstat[2]
            log.max_error[k] = emax
            k += 1
            phase[PHASE_UPDATE] += now_ns() - t4
            if status != STATUS_OK:
                break
            if not finite:
                status = STATUS_NONFINITE
                break
            if not inside:
                status = STATUS_LEFT_DOMAIN
                break
            if emax > s.density_cap:
                status = STATUS_DENSITY_CAP
                break
        return status, t, k, nl, n_rebuilds

    return advance


#: the step loop of a case without surface tension, and of one with it (the backend picks)
advance = _step_loop(False)
advance_capillary = _step_loop(True)
