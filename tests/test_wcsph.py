"""wcsph-numba's pieces against independent facts: the Tait equation of state and its
linearisation, delta-SPH's behaviour on a linear density field, the fused pair pass
against the one-term loops of solvers/common, and the adaptive step landing on the
output times."""
from __future__ import annotations

import numpy as np
import pytest

from sphbench.solvers.common.continuity import continuity_rate
from sphbench.solvers.common.density_diffusion import add_density_diffusion, renormalised_density_gradient
from sphbench.solvers.common.equation_of_state import TAIT_GAMMA, tait_density, tait_pressure
from sphbench.solvers.common.kernels import kernel_scale
from sphbench.solvers.common.neighbours import build_neighbour_list, fluid_rows
from sphbench.solvers.common.pressure_gradient import pressure_acceleration
from sphbench.solvers.common.viscosity import viscous_acceleration
from sphbench.conformance import scenes
from sphbench.solvers.interface import FLUID, BackendOptionError
from sphbench.solvers.wcsph_numba.backend import WCSPHNumba
from sphbench.solvers.wcsph_numba.pair_rates import pair_rates

RHO0 = 997.0


def test_tait_pressure_linearises_to_c0_squared_and_inverts():
    c0 = 20.0
    b = RHO0 * c0 ** 2 / TAIT_GAMMA
    e = np.array([-1e-4, 0.0, 1e-4, 0.01, 0.05])
    rho = RHO0 * (1 + e)
    p = np.zeros(len(e))
    rows = np.arange(len(e), dtype=np.int32)
    tait_pressure(rho, np.full(len(e), RHO0), np.full(len(e), b), rows, TAIT_GAMMA, p)
    np.testing.assert_allclose(p[:3], RHO0 * c0 ** 2 * e[:3], rtol=1e-3, atol=1e-12)   # dp/drho = c0^2 at rho0
    np.testing.assert_allclose(p[3:], b * ((1 + e[3:]) ** 7 - 1), rtol=1e-12)
    back = np.zeros(len(e))
    tait_density(p, np.full(len(e), RHO0), np.full(len(e), b), rows, TAIT_GAMMA, back)
    np.testing.assert_allclose(back, rho, rtol=1e-12)


def _block(n=16, d=1e-3):
    g = (np.arange(n) + 0.5) * d
    x, y = np.meshgrid(g, g)
    pos = np.column_stack([x.ravel(), y.ravel()])
    return pos, np.full(len(pos), FLUID, np.int8), d


def test_antuono_diffusion_leaves_a_linear_density_alone_where_molteni_does_not():
    pos, kind, d = _block()
    hk = kernel_scale(2 * d, "2h")
    start, index = build_neighbour_list(pos, kind, 2 * hk)
    rho = RHO0 * (1 + 0.01 * pos[:, 1] / pos[:, 1].max())       # a 1 % linear gradient, as under gravity
    mass = np.full(len(pos), RHO0 * d * d)
    grad = np.zeros_like(pos)
    fl = fluid_rows(kind)
    renormalised_density_gradient(pos, mass, rho, kind, fl, start, index, hk, grad)
    # the renormalised gradient is exact for a linear field, also at the block's edges
    np.testing.assert_allclose(grad[:, 1], 0.01 * RHO0 / pos[:, 1].max(), rtol=1e-9)
    np.testing.assert_allclose(grad[:, 0], 0.0, atol=1e-9 * 0.01 * RHO0 / pos[:, 1].max())
    antuono, molteni = np.zeros(len(pos)), np.zeros(len(pos))
    add_density_diffusion(pos, mass, rho, kind, fl, start, index, hk, 0.1, 10.0, grad, True, antuono)
    add_density_diffusion(pos, mass, rho, kind, fl, start, index, hk, 0.1, 10.0, grad, False, molteni)
    edge = (pos[:, 1] < 2 * d) | (pos[:, 1] > pos[:, 1].max() - 2 * d)
    scale = np.abs(molteni[edge]).mean()
    assert scale > 1e-3 * RHO0                       # Molteni & Colagrossi diffuse the gradient at the edges ...
    assert np.abs(antuono).max() < 1e-9 * scale      # ... Antuono et al.'s correction removes it


def test_the_fused_pair_pass_equals_the_one_term_loops():
    scene = scenes.collapse({"gravity", "viscosity"})
    rng = np.random.default_rng(7)
    d = scene.spacing
    hk = kernel_scale(2 * d, "2h")
    f = scene.kind == FLUID
    pos = scene.position.copy()
    pos[f] += rng.uniform(-0.2, 0.2, (f.sum(), 2)) * d
    vel = np.where(f[:, None], rng.normal(0, 0.1, pos.shape), 0.0)
    rho = RHO0 * (1 + rng.uniform(-0.01, 0.01, len(pos)))
    p = RHO0 * 10.0 ** 2 * (rho / RHO0 - 1)
    mu = np.full(len(pos), RHO0 * 1e-6)
    kind, mass = scene.kind, scene.mass
    start, index = build_neighbour_list(pos, kind, 2 * hk)
    grad = np.zeros_like(pos)
    fl = fluid_rows(kind)
    renormalised_density_gradient(pos, mass, rho, kind, fl, start, index, hk, grad)
    a1, a2, r1 = np.zeros_like(pos), np.zeros_like(pos), np.zeros(len(pos))
    pressure_acceleration(pos, mass, p / rho ** 2, fl, start, index, hk, 1, a1)
    viscous_acceleration(pos, vel, mass, rho, mu, kind, fl, start, index, hk, 0.0, 0.0, a2)
    continuity_rate(pos, vel, mass, kind, fl, start, index, hk, r1)
    add_density_diffusion(pos, mass, rho, kind, fl, start, index, hk, 0.1, 10.0, grad, True, r1)
    acc, drho = np.zeros_like(pos), np.zeros(len(pos))
    pair_rates(pos, vel, mass, kind, p / rho ** 2, rho, mu, fl, start, index, hk, 1, 1.0, True, 0.1 * hk * 10.0, grad, True,
               acc, drho)
    np.testing.assert_allclose(acc[f], (a1 + a2)[f], rtol=1e-10, atol=1e-10 * np.abs(a1).max())
    np.testing.assert_allclose(drho[f], r1[f], rtol=1e-10, atol=1e-10 * np.abs(r1).max())


def test_adaptive_steps_land_on_the_output_times_and_report_the_binding_limit():
    scene = scenes.collapse({"gravity", "viscosity", "free_surface"})
    out = WCSPHNumba().run(scene)
    np.testing.assert_array_equal(out.frame_times, scene.output_times)            # exactly, no interpolation
    dt = out.diagnostics["dt"]
    assert out.step_times[-1] == scene.end_time
    assert dt.sum() == pytest.approx(scene.end_time, rel=1e-12)
    c0 = out.info["sound_speed_m_s"]
    assert c0 == pytest.approx(10 * np.sqrt(2 * 9.81 * 2 * 0.02))                 # 10 sqrt(2 g H), H = 2a
    hk = out.info["kernel_scale_m"]
    assert np.all(dt <= 0.25 * hk / c0 * (1 + 1e-12))                              # CFL with |v| >= 0
    assert out.info["binding_dt_criterion"] == "cfl"
    # the case's dt is an upper bound
    scene.numerics = dict(scene.numerics, dt=2e-5)
    out = WCSPHNumba().run(scene)
    assert out.info["binding_dt_criterion"] == "case_dt" and dt.max() > 2e-5
    assert out.diagnostics["dt"].max() <= 2e-5 * (1 + 1e-9)      # (a last step may take 1e-9 more to land)


def test_options_are_checked_before_running():
    scene = scenes.collapse({"gravity"}, backend_options={"density_diffusion": "fick"})
    with pytest.raises(BackendOptionError, match="density_diffusion must be one of antuono, molteni, off; got 'fick'"):
        WCSPHNumba().run(scene)
    scene = scenes.collapse({"gravity"}, backend_options={"sound_speed_factor": 0.5})
    with pytest.raises(BackendOptionError, match="sound_speed_factor must be a number > 1"):
        WCSPHNumba().run(scene)
    still = scenes.patch(set(), internal=False)
    with pytest.raises(BackendOptionError, match="no speed to scale the artificial sound speed"):
        WCSPHNumba().run(still)
