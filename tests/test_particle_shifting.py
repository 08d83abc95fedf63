"""Particle shifting (Lind et al. 2012 with Skillen et al. 2013's coefficient): it orders a
disordered block, moves nothing at rest or on the surface, and never touches velocities."""
import numpy as np

from sphbench.solvers.common.kernels import lattice_kernel_sum
from sphbench.solvers.common.neighbours import build_list
from sphbench.solvers.common.particle_shifting import shift_particles
from sphbench.solvers.interface import FLUID

D = 1.0e-3
HK = 2.0 * D
RHO0 = 1000.0


def _block(n=24, amplitude=0.2, seed=1):
    g = (np.arange(n) + 0.5) * D
    x, y = np.meshgrid(g, g)
    pos = np.column_stack([x.ravel(), y.ravel()])
    pos += np.random.default_rng(seed).uniform(-amplitude, amplitude, pos.shape) * D
    kind = np.full(len(pos), FLUID, np.int8)
    mass = np.full(len(pos), RHO0 * D * D / lattice_kernel_sum(D, HK))
    return np.ascontiguousarray(pos), kind, mass


def _concentration_gradient(pos, kind, mass, rows):
    from sphbench.solvers.common.kernels import dw_array
    d = pos[rows, None, :] - pos[None, :, :]
    r = np.linalg.norm(d, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        g = np.where(r > 0, dw_array(r, HK) / r, 0.0) * (mass / RHO0)[None, :]
    return np.hypot((g * d[..., 0]).sum(1), (g * d[..., 1]).sum(1))


def test_shifting_orders_a_disordered_interior_and_leaves_velocities_alone():
    pos, kind, mass = _block()
    n = len(pos)
    vel = np.tile([0.3, -0.1], (n, 1))
    rho = np.full(n, RHO0)
    inner = np.flatnonzero(np.all((pos > 6 * D) & (pos < 18 * D), axis=1))
    surf = np.zeros(n, np.int8)
    edge = ~np.all((pos > 3 * D) & (pos < 21 * D), axis=1)
    surf[edge] = 1                                   # the outer rows stand for a free surface
    before = _concentration_gradient(pos, kind, mass, inner)
    v0, p0 = vel.copy(), pos.copy()
    grad = np.zeros((n, 2))
    for _ in range(40):
        nl = build_list(pos, kind, 2.0 * HK + 0.5 * D)
        shift_particles(pos, vel, mass, rho, surf, nl.fluid, nl.start, nl.index, HK, 2.0, 1e-3, grad)
    after = _concentration_gradient(pos, kind, mass, inner)
    assert np.sqrt(np.mean(after ** 2)) < 0.5 * np.sqrt(np.mean(before ** 2))
    np.testing.assert_array_equal(vel, v0)                          # no momentum, no viscosity
    np.testing.assert_array_equal(pos[edge], p0[edge])              # surface particles stay


def test_no_shift_at_rest():
    pos, kind, mass = _block()
    n = len(pos)
    ref = pos.copy()
    nl = build_list(pos, kind, 2.0 * HK + 0.5 * D)
    largest = shift_particles(pos, np.zeros((n, 2)), mass, np.full(n, RHO0), np.zeros(n, np.int8), nl.fluid,
                              nl.start, nl.index, HK, 2.0, 1e-3, np.zeros((n, 2)))
    assert largest == 0.0
    np.testing.assert_array_equal(pos, ref)
