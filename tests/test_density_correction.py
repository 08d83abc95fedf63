"""Density homogenisation (seed eqs. 5-9) brings a perturbed lattice within tolerance.

The check is independent of the solver: the densities of the returned
positions are recomputed here by a brute-force kernel sum.
"""
import numpy as np
import pytest

from sphbench.solvers.common.kernels import lattice_kernel_sum, w_array
from sphbench.solvers.interface import FLUID, WALL, Material, Scene
from sphbench.solvers.isph_numba.backend import ISPHNumba

D = 1e-3
RHO0 = 1000.0


def boxed_block(n=20, layers=4, amplitude=0.2, seed=0):
    g = (np.arange(-layers, n + layers) + 0.5) * D
    x, y = np.meshgrid(g, g)
    pts = np.column_stack([x.ravel(), y.ravel()])
    inside = np.all((pts > 0) & (pts < n * D), axis=1)
    rng = np.random.default_rng(seed)
    fluid = pts[inside] + rng.uniform(-amplitude, amplitude, (inside.sum(), 2)) * D
    walls = pts[~inside]
    pos = np.concatenate([fluid, walls])
    kind = np.concatenate([np.full(len(fluid), FLUID), np.full(len(walls), WALL)]).astype(np.int8)
    return pos, kind


def summation_density(pos, mass, hk, targets):
    d = np.linalg.norm(pos[targets, None, :] - pos[None, :, :], axis=-1)
    return (w_array(d, hk) * mass[None, :]).sum(axis=1)


@pytest.mark.parametrize("options", [
    {"variant": "literal"},
    {"variant": "default", "correction": "two-sided", "deficit_compensation": False},
])
def test_perturbed_lattice_within_tolerance_after_one_step(options):
    pos, kind = boxed_block()
    hk = 2 * D
    mass = np.full(len(pos), RHO0 * D * D / lattice_kernel_sum(D, hk))
    tol = 0.01
    fluid = np.flatnonzero(kind == FLUID)
    before = summation_density(pos, mass, hk, fluid) / RHO0 - 1
    assert np.max(np.abs(before)) > 3 * tol        # the perturbation is well out of tolerance
    dt = 1e-4
    scene = Scene(case="perturbed", position=pos, velocity=np.zeros_like(pos), mass=mass, kind=kind,
                  material=np.zeros(len(pos), np.int32), materials=(Material("m", RHO0, 1e-6),),
                  physics=frozenset(), gravity=(0.0, 0.0), spacing=D, end_time=dt,
                  output_times=np.array([0.0, dt]),
                  numerics={"h_factor": 2.0, "kernel_support": "2h", "dt": dt, "density_tolerance": tol},
                  backend_options=options, bounds=(-1, 1, -1, 1))
    out = ISPHNumba().run(scene)
    new = np.column_stack([out.frames["x"][-1], out.frames["y"][-1]])
    assert np.allclose(new[kind == WALL], pos[kind == WALL])          # walls never move
    after = summation_density(new, mass, hk, fluid) / RHO0 - 1
    assert np.max(np.abs(after)) <= tol * (1 + 1e-9)
    assert out.diagnostics["correction_iterations"][0] >= 1


def _one_step(pos, kind, mass, options, tol, dt=1e-4, steps=1, velocity=None):
    scene = Scene(case="perturbed", position=pos, velocity=np.zeros_like(pos) if velocity is None else velocity,
                  mass=mass, kind=kind, material=np.zeros(len(pos), np.int32), materials=(Material("m", RHO0, 1e-6),),
                  physics=frozenset(), gravity=(0.0, 0.0), spacing=D, end_time=steps * dt,
                  output_times=np.array([0.0, steps * dt]),
                  numerics={"h_factor": 2.0, "kernel_support": "2h", "dt": dt, "density_tolerance": tol},
                  backend_options=options, bounds=(-1, 1, -1, 1))
    return ISPHNumba().run(scene)


def test_default_correction_removes_compression_and_leaves_expansion():
    """The default variant as it runs (one-sided, kernel-deficit compensation, compression-rate
    limit, Thomas-Couchman gradient, wall contact): after one step no fluid particle's
    summation density, recomputed here, is compressed beyond the tolerance; the constraint
    density it reports is the summation density plus a deficit >= 0; and, one-sided, the
    expanded particles are not pulled together (some stay well under rho0).  The box is open at
    the top: in a closed box full of fluid the deficit compensation makes the constraint
    infeasible (the expanded particles, filled up to rho0 by their deficit, leave the
    compressed ones no room; measured: the loop stalls at a 2 % error), which a free-surface
    flow never meets."""
    pos, kind = boxed_block(amplitude=0.25, seed=3)
    open_top = (kind == FLUID) | (pos[:, 1] < 20 * D)
    pos, kind = pos[open_top], kind[open_top]
    hk = 2 * D
    mass = np.full(len(pos), RHO0 * D * D / lattice_kernel_sum(D, hk))
    tol = 0.01
    fluid = np.flatnonzero(kind == FLUID)
    before = summation_density(pos, mass, hk, fluid) / RHO0 - 1
    assert before.max() > 3 * tol and before.min() < -3 * tol
    out = _one_step(pos, kind, mass, {}, tol)
    new = np.column_stack([out.frames["x"][-1], out.frames["y"][-1]])
    assert np.allclose(new[kind == WALL], pos[kind == WALL])
    after = summation_density(new, mass, hk, fluid) / RHO0 - 1
    constraint = out.frames["rho"][-1][fluid] / RHO0 - 1
    assert after.max() <= tol * (1 + 1e-9), after.max()
    assert constraint.max() <= tol * (1 + 1e-9)
    assert np.all(constraint >= after - 1e-12)                      # the deficit is never negative
    assert after.min() < -3 * tol                                   # one-sided: expansion left alone
    assert out.diagnostics["correction_iterations"][0] >= 1


def test_rate_limit_stops_an_under_dense_layer_being_pressed_into_a_wall():
    """The compression-rate limit: one layer of fluid (under-dense: 0.67 rho0 from its truncated
    kernel) thrown at a floor at 0.3 m/s, 1.5 d above its face, for 60 steps (1.8 d of travel).
    Without the limit (and without the contact and the deficit compensation) it feels no
    pressure until its kernel is compressed into the wall: it ends 0.07 d off the face, still
    falling at 0.17 m/s.  The limit lets it gain at most the tolerance per step: it is stopped
    about a spacing above the face."""
    g = (np.arange(-4, 24) + 0.5) * D
    wx, wy = np.meshgrid(g, -(np.arange(4) + 0.5) * D)
    layer = np.column_stack([(np.arange(0, 20) + 0.5) * D, np.full(20, 1.5 * D)])
    pos = np.vstack([np.column_stack([wx.ravel(), wy.ravel()]), layer])
    kind = np.concatenate([np.full(wx.size, WALL), np.full(len(layer), FLUID)]).astype(np.int8)
    hk = 2 * D
    mass = np.full(len(pos), RHO0 * D * D / lattice_kernel_sum(D, hk))
    vel = np.zeros_like(pos)
    vel[kind == FLUID, 1] = -0.3
    base = {"wall_contact": 0.0, "deficit_compensation": False}
    free = _one_step(pos, kind, mass, dict(base, compression_rate_limit=False), 0.01, steps=60, velocity=vel)
    held = _one_step(pos, kind, mass, dict(base, compression_rate_limit=True), 0.01, steps=60, velocity=vel)
    fluid = kind == FLUID
    y_free, v_free = free.frames["y"][-1][fluid], free.frames["v"][-1][fluid]
    y_held, v_held = held.frames["y"][-1][fluid], held.frames["v"][-1][fluid]
    assert y_free.min() < 0.25 * D and v_free.mean() < -0.1, (y_free.min() / D, v_free.mean())
    assert y_held.min() > 0.9 * D and abs(v_held.mean()) < 0.05, (y_held.min() / D, v_held.mean())
