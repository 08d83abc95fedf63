"""Density homogenisation (Okaji et al. 2002), seed eqs. (5)-(9): the position
correction in fictitious time t*.

Real time is frozen after the inertial move; the particles are then moved by
the pressure gradient of a linear equation of state until every fluid
particle's density is within ``tol`` of the reference density:

    (6)  dv*_a/dt* = - sum_b m_b (p_a/rho_a^2 + p_b/rho_b^2) grad_a W_ab
    (7)  p = c^2 (rho - rho0)
    (8)  r*_a <- r*_a + 1/2 (dv*_a/dt*) dt*^2,     dt* = alpha h_k / c

With dt* = alpha h_k / c the sound speed cancels: each iteration moves a
particle by 1/2 alpha^2 h_k^2 times the acceleration computed with
p = rho0 e, e = (rho - rho0)/rho0.  So the code never needs c.

Physical pressure.  The correction displaces particle a by dr_a in a step of
length dt; eq. (9) turns that into a velocity change dr_a/dt, i.e. the
impulse of a pressure gradient, dr_a = -(dt^2/rho) grad p.  Because every
iteration's displacement is the gradient of its EOS pressure, the physical
pressure is the sum over the iterations of the step,

    p_phys = sum_k 1/2 alpha^2 h_k^2 rho0 e_k / dt^2     [Pa],

which is what ``pressure`` accumulates.  It is gauge pressure: 0 where the
density is at the reference (the free surface).

Options (see the backend's documentation for measured effects):

* ``one_sided``: only compression is corrected (e = max(e, 0)); the literal
  reading is two-sided (|e| <= tol);
* ``min_iterations``: iterate at least this many times every step (the
  literal reading: 0, i.e. only when some particle is out of tolerance);
* ``surface_mode``: the density given to surface particles: 0 = rho0,
  1 = the mean density of the interior fluid particles (the seed's wording),
  2 = their own (constraint) density, like every other particle;
* ``rate_limit`` (compression-rate limit for under-dense particles): a fluid
  particle whose constraint density is below rho0 (a truncated kernel: a thin
  film, a splash, a surface not present at t = 0) has as its target not rho0
  but its density at the end of the previous step, so it cannot be compressed
  from one step to the next beyond the tolerance.  Without it such a particle
  feels no pressure until its kernel is compressed up to rho0: a thin film
  sliding along a floor sinks into the wall particles (dam break, a/dx = 20:
  24 wall crossings).  Particles at or above rho0 keep the target rho0.
* ``deficit``: kernel-deficit compensation.  A particle near the free surface
  or in a wall corner has a truncated kernel, so its summation density lies
  below rho0 although the fluid there is not expanded.  Its constraint density
  is its summation density plus ``deficit``: the deficit it had in the initial
  (uncompressed) configuration, faded by :func:`relax_deficit` once its kernel
  fills.  This is what the continuity-equation density of weakly compressible
  SPH does implicitly (it equals the summation density plus a per-particle
  constant).  Zero everywhere switches it off.

* ``grad_mode``: the kernel gradient of eq. (6): 0 = M4, 1 = Thomas-Couchman
  (``kernels.dw_m4_tc``).  At h_k = 2d the nearest neighbours sit at q = 1/2,
  inside q < 2/3 where the M4 gradient magnitude falls to 0 (W'' < 0): under a
  compressive (positive) pressure this is the pairing instability, and on the
  hydrostatic tank rows of particles pair up and the recovered pressure
  alternates row by row (nz = 20: layer means 0.4 ... 1.6 of rho g (H - y));
* the force stays the symmetric form of eq. (6): a kernel-gradient-corrected
  (Bonet & Lok 1999) difference form was tried and blew up within 0.01 s on the
  hydrostatic tank (20 across H), so it was removed;
* ``(gx, gy)``: when non-zero, walls add Adami (2012)'s hydrostatic term to the
  kernel mean of the fluid errors (``walls.extrapolate_wall_pressure``); without it the bottom
  wall is under-pressed and the two fluid rows above it carry +-8 % errors.

* ``contact`` (walls): the wall-contact constraint of ``common.wall_contact`` -- the wall's
  share of a fluid particle's density at most its value ``contact`` off the face -- is
  projected before every evaluation of the densities, so the loop ends with both the density
  and the contact constraint met.  Without it the kernel wall lets an under-dense particle (a
  film, a surge tip, a contact line) through: it carries no compressive pressure.

Returns the number of iterations done, the final max error and whether the
loop converged; the caller stops the run when it did not.
"""
from numba import prange

from ..common.compiled import compiled
from ..common.density import summation_density
from ..common.pressure_gradient import pressure_acceleration
from ..common.wall_contact import project_wall_contact
from ..common.walls import extrapolate_wall_pressure


@compiled()
def _interior_mean_ratio(rho, rho0, deficit, surf, fluid):
    """Mean of (rho + deficit) / rho0 over the non-surface fluid rows (1 if there are none)."""
    s = 0.0
    c = 0
    for a in range(fluid.shape[0]):
        i = fluid[a]
        if surf[i] == 0:
            s += (rho[i] + deficit[i]) / rho0[i]
            c += 1
    return s / c if c > 0 else 1.0


@compiled(parallel=True)
def _errors(rho, rho0, target, deficit, surf, surface_mode, mean_ratio, one_sided, fluid, err, pr2):
    """Relative density error e of the fluid rows into ``err``, and the correction's
    pressure over density squared, rho0 e / rho^2, into ``pr2``; returns max |e| over
    non-surface fluid.

    ``rho`` holds summation densities on entry; on exit the constraint density
    (summation + ``deficit``, surface substitution applied).
    """
    emax = 0.0
    for a in prange(fluid.shape[0]):
        i = fluid[a]
        rho[i] += deficit[i]
        if surf[i] != 0 and surface_mode != 2:
            rho[i] = rho0[i] * (mean_ratio if surface_mode == 1 else 1.0)
        e = (rho[i] - target[i]) / rho0[i]
        if one_sided and e < 0.0:
            e = 0.0
        err[i] = e
        pr2[i] = rho0[i] * e / (rho[i] * rho[i])
        if surf[i] == 0:
            emax = max(emax, abs(e))
    return emax


@compiled(parallel=True)
def _wall_pressure(werr, rho0, rho, one_sided, walls, pr2):
    """The walls' rho0 e / rho^2 from their extrapolated error."""
    for a in prange(walls.shape[0]):
        i = walls[a]
        e = werr[i]
        if one_sided and e < 0.0:
            e = 0.0
        pr2[i] = rho0[i] * e / (rho[i] * rho[i])


@compiled(parallel=True)
def _displace(pos, acc, coef, rho0, err, pressure, pcoef, fluid):
    for a in prange(fluid.shape[0]):
        i = fluid[a]
        pos[i, 0] += coef * acc[i, 0]
        pos[i, 1] += coef * acc[i, 1]
        pressure[i] += pcoef * rho0[i] * err[i]


@compiled(parallel=True)
def relax_deficit(rho, rho0, fluid, tol, deficit, constraint):
    """Kernel-deficit compensation, after a step: the stored deficit of a particle
    never exceeds what it lacks of rho0 (1 + tol), so it fades once the
    particle's kernel fills, but not while the particle only breathes within the
    tolerance.  ``rho``: summation densities, or (``constraint``) the constraint
    densities, which hold the deficit."""
    for a in prange(fluid.shape[0]):
        i = fluid[a]
        rho_sum = rho[i] - deficit[i] if constraint else rho[i]
        deficit[i] = min(deficit[i], max(rho0[i] * (1.0 + tol) - rho_sum, 0.0))


@compiled()
def correct_density(pos, mass, kind, rho0, rho, deficit, surf, nl, hk, alpha, dt,
                    tol, min_iterations, max_iterations, one_sided, surface_mode,
                    grad_mode, gx, gy, rate_limit, faces, contact, depth, target, err, werr, pr2, acc, pressure,
                    contact_log):
    """Run the correction loop in place on ``pos``; accumulate ``pressure`` [Pa].

    ``nl`` is the neighbour list (``common.neighbours.NeighbourList``: its fluid rows
    are corrected, its wall rows take the extrapolated error); ``err``, ``werr``,
    ``pr2``, ``target`` (N,) and ``acc`` (N, 2) are work arrays.
    Wall rows of ``rho`` must hold the wall's reference density.
    ``grad_mode``: 0 = M4 kernel gradient, 1 = Thomas-Couchman; (gx, gy): the
    gravity of the step for the walls' hydrostatic term (0, 0 = plain kernel mean);
    ``rate_limit``: the target density of a fluid particle below rho0 is its density
    at the end of the previous step (held in ``rho`` on entry), see the module notes;
    ``faces``, ``contact`` [m] (0 = off), ``depth`` [m]: the wall-contact constraint
    (``common.wall_contact``), projected before every evaluation of the densities, so the
    loop ends with both constraints met; it counts as converged only when the largest
    contact violation found is within ``tol``.  ``contact_log`` (3,) receives the step's
    contact impulse sum m dr x, y [kg m-1] (divide by dt for momentum) and the number of
    projections.
    """
    start = nl.start
    index = nl.index
    fluid = nl.fluid
    walls = nl.walls
    coef = 0.5 * alpha * alpha * hk * hk
    pcoef = coef / (dt * dt)
    for a in range(fluid.shape[0]):
        i = fluid[a]
        pressure[i] = 0.0
        target[i] = min(rho0[i], rho[i]) if rate_limit else rho0[i]
    it = 0
    emax = 0.0
    contact_log[:] = 0.0
    while True:
        cmax = 0.0
        if contact > 0.0:
            cmax, _, jx, jy, moved = project_wall_contact(pos, mass, kind, rho0, fluid, start, index, hk, faces,
                                                             contact, depth, tol)
            contact_log[0] += jx
            contact_log[1] += jy
            contact_log[2] += moved
        summation_density(pos, mass, fluid, start, index, hk, rho)
        mean_ratio = _interior_mean_ratio(rho, rho0, deficit, surf, fluid) if surface_mode == 1 else 1.0
        emax = _errors(rho, rho0, target, deficit, surf, surface_mode, mean_ratio, one_sided, fluid, err, pr2)
        if (emax <= tol and cmax <= tol and it >= min_iterations) or it >= max_iterations:
            break
        # walls: the kernel mean of the neighbouring fluid errors plus, when (gx, gy) != 0,
        # Adami et al. (2012)'s hydrostatic term g . (r_w - r_f) rho_f / (rho0_f c_eff^2),
        # which continues the pressure gradient into the wall (g / pcoef is g in error units).
        # The physical pressure is the sum over the passes, so the gravity term enters the
        # first pass only (once per step).  One-sided: a wall never pulls (no tension),
        # also where the term is negative (walls above the fluid).
        gs = 1.0 / pcoef if it == 0 else 0.0
        extrapolate_wall_pressure(pos, kind, err, rho, rho0, walls, start, index, hk, gx * gs, gy * gs, werr)
        _wall_pressure(werr, rho0, rho, one_sided, walls, pr2)
        pressure_acceleration(pos, mass, pr2, fluid, start, index, hk, grad_mode, acc)
        _displace(pos, acc, coef, rho0, err, pressure, pcoef, fluid)
        it += 1
    converged = emax <= tol and cmax <= tol
    return it, emax, converged
