"""Conservation properties of the discrete operators (fluid-only clouds)."""
import numpy as np
import pytest

from sphbench.solvers.common.neighbours import build_neighbour_list, fluid_rows
from sphbench.solvers.common.pressure_gradient import pressure_acceleration
from sphbench.solvers.common.viscosity import viscous_acceleration


def cloud(n=400, seed=0):
    rng = np.random.default_rng(seed)
    pos = rng.random((n, 2)) * 0.02
    mass = rng.uniform(0.5, 1.5, n) * 1e-3
    rho = rng.uniform(950, 1050, n)
    kind = np.zeros(n, np.int8)
    return rng, pos, mass, rho, kind


@pytest.mark.parametrize("grad_mode", [0, 1])
def test_symmetric_pressure_term_conserves_momentum(grad_mode):
    rng, pos, mass, rho, kind = cloud()
    p = rng.uniform(-100, 1000, len(pos))
    hk = 1.5e-3
    start, index = build_neighbour_list(pos, kind, 2 * hk)
    acc = np.zeros_like(pos)
    pressure_acceleration(pos, mass, p / rho ** 2, fluid_rows(kind), start, index, hk, grad_mode, acc)
    total = (mass[:, None] * acc).sum(axis=0)
    scale = np.abs(mass[:, None] * acc).sum()
    assert scale > 0
    assert np.all(np.abs(total) < 1e-12 * scale)


def test_pressure_term_on_uniform_pressure_lattice_is_zero_inside():
    # constant pressure exerts no force on a particle with a full kernel
    d = 1e-3
    g = (np.arange(30) + 0.5) * d
    x, y = np.meshgrid(g, g)
    pos = np.column_stack([x.ravel(), y.ravel()])
    n = len(pos)
    kind = np.zeros(n, np.int8)
    hk = 2 * d
    start, index = build_neighbour_list(pos, kind, 2 * hk)
    acc = np.zeros_like(pos)
    rho = np.full(n, 1000.0)
    pressure_acceleration(pos, np.full(n, 1e-3), 500.0 / rho ** 2, fluid_rows(kind), start, index, hk, 0, acc)
    inner = np.all((pos > 5 * d) & (pos < 25 * d), axis=1)
    assert np.max(np.abs(acc[inner])) < 1e-9 * np.max(np.abs(acc))


@pytest.mark.parametrize("av", [0.0, 0.1])
def test_viscous_term_conserves_momentum(av):
    rng, pos, mass, rho, kind = cloud(seed=3)
    vel = rng.normal(0, 0.1, pos.shape)
    mu = np.full(len(pos), 1e-3)
    hk = 1.5e-3
    start, index = build_neighbour_list(pos, kind, 2 * hk)
    acc = np.zeros_like(pos)
    viscous_acceleration(pos, vel, mass, rho, mu, kind, fluid_rows(kind), start, index, hk, av, 5.0, acc)
    total = (mass[:, None] * acc).sum(axis=0)
    assert np.all(np.abs(total) < 1e-12 * np.abs(mass[:, None] * acc).sum())
    # and it dissipates kinetic energy
    assert np.sum(mass * np.einsum("ij,ij->i", vel, acc)) < 0
