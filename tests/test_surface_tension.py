"""Surface tension: the curvature fit on sampled arcs of known radius, the
surface layer on a lattice disc, the Laplace acceleration's direction, and the
surface-energy force against Young-Laplace and the gradient of the perimeter."""
import math

import numpy as np
import pytest

from sphbench.solvers.common.neighbours import build_neighbour_list, fluid_rows
from sphbench.solvers.common.surface_tension import (END_FREE, END_NEUTRAL, END_PULL, fit_curvature, laplace_acceleration, surface_chain,
                                                     surface_curvature, surface_energy_acceleration, surface_layer)
from sphbench.solvers.interface import FLUID, WALL


def _arc(radius, d, n_points, convex=True, offset=0):
    """n_points on a circle of `radius`, spaced d along it, one of them at the
    origin; frame: tangent xi, outward normal eta (centre at (0, -R) if convex)."""
    k = np.arange(n_points) - n_points // 2 + offset
    phi = k * d / radius
    xi = radius * np.sin(phi)
    if convex:
        eta = radius * (np.cos(phi) - 1.0)
    else:
        eta = radius * (1.0 - np.cos(phi))
    # the particle itself first, as surface_curvature puts it
    order = np.argsort(np.abs(k))
    return np.ascontiguousarray(xi[order]), np.ascontiguousarray(eta[order])


@pytest.mark.parametrize("radius_in_d", [3.0, 5.0, 10.0, 40.0])
@pytest.mark.parametrize("convex", [True, False])
def test_circle_fit_recovers_radius_from_8_points(radius_in_d, convex):
    d = 1e-3
    R = radius_in_d * d
    xi, eta = _arc(R, d, 8, convex)
    kappa, status = fit_curvature(xi, eta, 8, 4 * d)
    assert status == 0
    assert (kappa > 0) == convex
    assert abs(1.0 / abs(kappa) - R) / R < 0.02


def test_circle_fit_on_noisy_arc_within_2_percent_of_radius_when_noise_is_small():
    rng = np.random.default_rng(3)
    d, R = 1e-3, 8e-3
    xi, eta = _arc(R, d, 8)
    errs = []
    for _ in range(50):
        e = eta + rng.normal(0.0, 1e-4 * d, size=eta.shape)
        kappa, _ = fit_curvature(xi, e, 8, 4 * d)
        errs.append(abs(1.0 / kappa - R) / R)
    assert max(errs) < 0.02


def test_flat_surface_gives_zero_curvature_and_few_points_none():
    xi = np.linspace(-3e-3, 3e-3, 7)
    order = np.argsort(np.abs(xi))
    kappa, status = fit_curvature(np.ascontiguousarray(xi[order]), np.zeros(7), 7, 4e-3)
    assert status == 1 and abs(kappa) < 1e-9
    kappa, status = fit_curvature(np.zeros(2), np.zeros(2), 2, 4e-3)
    assert status == 2 and kappa == 0.0


def _disc(R, d):
    """Concentric rings d apart, each with round(2 pi r / d) particles: a smooth rim
    (a square lattice's rim is a staircase whose local curvature is not 1/R)."""
    pts = [np.zeros((1, 2))]
    for r in np.arange(d, R + 1e-12, d):
        n = int(round(2 * np.pi * r / d))
        phi = (np.arange(n) + 0.5 * (round(r / d) % 2)) * 2 * np.pi / n
        pts.append(np.column_stack([r * np.cos(phi), r * np.sin(phi)]))
    return np.ascontiguousarray(np.concatenate(pts))


def test_disc_surface_layer_is_one_layer_and_curvature_is_near_one_over_R():
    d, R = 1e-3, 20e-3
    pos = _disc(R, d)
    kind = np.full(len(pos), FLUID, np.int8)
    hk = 2 * d
    start, index = build_neighbour_list(pos, kind, 2 * hk)
    flags = np.zeros(len(pos), np.int8)
    normal = np.zeros_like(pos)
    surface_layer(pos, kind, fluid_rows(kind), start, index, hk, 0.15 * d, flags, normal)
    r = np.hypot(pos[:, 0], pos[:, 1])
    flagged = r[flags == 1]
    # the outermost layer only: every flagged particle on the rim
    assert flagged.min() > R - 0.5 * d
    # the whole rim
    assert len(flagged) == int(round(2 * np.pi * R / d))
    # outward normals
    radial = pos[flags == 1] / r[flags == 1, None]
    assert np.all(np.einsum("ij,ij->i", radial, normal[flags == 1]) > 0.8)
    kappa = np.zeros(len(pos))
    status = np.zeros(len(pos), np.int64)
    length = np.zeros(len(pos))
    surface_curvature(pos, kind, flags, normal, start, index, 2 * hk, kappa, status, length)
    k = kappa[flags == 1]
    assert np.all(k > 0)                                    # convex everywhere
    assert np.all(np.abs(k * R - 1.0) < 0.05)
    # Laplace acceleration points inward
    acc = np.zeros_like(pos)
    # each rim particle stands for its share of the perimeter
    assert np.sum(length[flags == 1]) == pytest.approx(2 * np.pi * R, rel=0.01)
    mass = np.full(len(pos), 1000.0 * d * d)
    laplace_acceleration(kind, flags, normal, kappa, length, np.full(len(pos), 0.072), mass, acc)
    assert np.all(np.einsum("ij,ij->i", acc[flags == 1], radial) < 0)
    assert np.all(acc[flags == 0] == 0)


def _surface_energy(pos, d, gamma=0.072, rho=1000.0, ends=END_NEUTRAL):
    kind = np.full(len(pos), FLUID, np.int8)
    hk = 2 * d
    start, index = build_neighbour_list(pos, kind, 2 * hk)
    flags = np.zeros(len(pos), np.int8)
    normal = np.zeros_like(pos)
    surface_layer(pos, kind, fluid_rows(kind), start, index, hk, 0.15 * d, flags, normal)
    side = np.full((len(pos), 2), -1, np.int64)
    surface_chain(pos, kind, flags, normal, start, index, hk, side)
    mass = np.full(len(pos), rho * d * d)
    acc = np.zeros_like(pos)
    surface_energy_acceleration(pos, kind, flags, side, start, index, np.full(len(pos), gamma), mass, 2 * d, ends, False, acc)
    return flags, side, mass, acc


def test_surface_energy_force_is_the_laplace_pressure_on_a_disc_with_no_resultant_or_torque():
    d, R, gamma = 1e-3, 20e-3, 0.072
    pos = _disc(R, d)
    flags, side, mass, acc = _surface_energy(pos, d, gamma)
    rim = flags == 1
    n_rim = int(round(2 * np.pi * R / d))
    assert rim.sum() == n_rim
    # the chain is one closed polygon: every rim particle has a neighbour on both sides,
    # and its neighbour ahead has it behind
    assert np.all(side[rim] >= 0)
    ahead = side[rim, 0]
    assert np.all(side[ahead, 1] == np.flatnonzero(rim))
    f = acc * mass[:, None]
    r = np.hypot(pos[:, 0], pos[:, 1])
    radial = pos / np.maximum(r, 1e-30)[:, None]
    # Young-Laplace: inward, gamma/R times the arc each particle stands for (2 pi R / n)
    inward = -np.einsum("ij,ij->i", f[rim], radial[rim])
    assert inward == pytest.approx(np.full(n_rim, gamma / R * 2 * np.pi * R / n_rim), rel=1e-3)
    # pairwise along edges: no resultant and no torque (to round-off), nothing off the rim
    scale = gamma * n_rim
    assert abs(f[:, 0].sum()) < 1e-12 * scale and abs(f[:, 1].sum()) < 1e-12 * scale
    assert abs(np.sum(pos[:, 0] * f[:, 1] - pos[:, 1] * f[:, 0])) < 1e-12 * scale * R
    assert np.all(acc[~rim] == 0)


def test_surface_energy_force_is_minus_gamma_times_the_gradient_of_the_perimeter():
    """An independent check of conservativeness: the force on a rim particle against the
    central difference of gamma x (the length of the closed polygon through the rim)."""
    d, R, gamma = 1e-3, 12e-3, 0.05
    rng = np.random.default_rng(3)
    pos = _disc(R, d)
    pos += rng.normal(0.0, 0.03 * d, pos.shape)
    flags, side, mass, acc = _surface_energy(pos, d, gamma)
    rim = np.flatnonzero(flags == 1)
    assert np.all(side[rim] >= 0) and np.all(side[side[rim, 0], 1] == rim)
    order = [rim[0]]                         # walk the polygon
    while True:
        nxt = side[order[-1], 0]
        if nxt == order[0]:
            break
        order.append(nxt)
    assert sorted(order) == sorted(rim.tolist())

    def perimeter(p):
        ring = p[order]
        return np.sum(np.hypot(*(np.roll(ring, -1, axis=0) - ring).T))

    eps = 1e-4 * d
    for i in rim[::7]:
        grad = np.zeros(2)
        for c in range(2):
            plus, minus = pos.copy(), pos.copy()
            plus[i, c] += eps
            minus[i, c] -= eps
            grad[c] = (perimeter(plus) - perimeter(minus)) / (2 * eps)
        assert acc[i] * mass[i] == pytest.approx(-gamma * grad, rel=1e-6, abs=1e-9 * gamma)


def _arc_chain(R, n, span, gamma, wall_below=False, wall_shift=0.0):
    """n points on an arc of radius R from angle 0 to ``span``, chained in order (an open
    polygon); optionally rows of wall particles below the first point (a flat lattice wall,
    its top row d below, shifted sideways by ``wall_shift`` spacings)."""
    d = R * span / (n - 1)
    phi = np.linspace(0.0, span, n)
    pos = np.column_stack([R * np.cos(phi), R * np.sin(phi)])
    kind = np.full(n, FLUID, np.int8)
    if wall_below:
        gx, gy = np.meshgrid(R + d * (np.arange(-6, 7) + wall_shift), -d * np.arange(1, 5))
        pos = np.concatenate([pos, np.column_stack([gx.ravel(), gy.ravel()])])
        kind = np.concatenate([kind, np.full(gx.size, WALL, np.int8)])
    m = len(pos)
    start, index = build_neighbour_list(pos, kind, 4 * d)
    flags = (kind == FLUID).astype(np.int8)
    side = np.full((m, 2), -1, np.int64)
    side[:n - 1, 0] = np.arange(1, n)
    side[1:n, 1] = np.arange(n - 1)
    mass = np.full(m, 1000.0 * d * d)
    return pos, kind, flags, side, start, index, np.full(m, gamma), mass, d


@pytest.mark.parametrize("ends", [END_FREE, END_PULL, END_NEUTRAL])
def test_surface_energy_force_on_an_open_arc_at_its_ends(ends):
    """An open chain with no wall (a gap in the layer at both ends): interior vertices carry
    the Laplace pressure of the circle through the arc.  With free ends (and 'neutral',
    which pulls only ends next to a wall) the end particles take no pull and the chain's
    resultant is the line tension at its two ends; with pulled ends the end edges pull the
    ends inward with gamma and the resultant vanishes (pairwise)."""
    R, gamma, n = 10e-3, 0.03, 21
    pos, kind, flags, side, start, index, g, mass, d = _arc_chain(R, n, np.pi / 2, gamma)
    acc = np.zeros_like(pos)
    surface_energy_acceleration(pos, kind, flags, side, start, index, g, mass, 2 * d, ends, False, acc)
    f = acc * mass[:, None]
    radial = pos / R
    inner = slice(1, n - 1)
    dphi = np.pi / 2 / (n - 1)
    # interior: inward 2 gamma sin(dphi / 2) (-> gamma kappa ds), no tangential part
    assert -np.einsum("ij,ij->i", f[inner], radial[inner]) == pytest.approx(np.full(n - 2, 2 * gamma * np.sin(dphi / 2)),
                                                                             rel=1e-12)
    assert np.abs(f[inner, 0] * radial[inner, 1] - f[inner, 1] * radial[inner, 0]).max() < 1e-12 * gamma
    e_first = (pos[1] - pos[0]) / np.linalg.norm(pos[1] - pos[0])
    e_last = (pos[-2] - pos[-1]) / np.linalg.norm(pos[-2] - pos[-1])
    if ends == END_PULL:
        assert f[0] == pytest.approx(gamma * e_first, rel=1e-12)
        assert f[-1] == pytest.approx(gamma * e_last, rel=1e-12)
        assert np.abs(f.sum(axis=0)).max() < 1e-12 * gamma
    else:
        assert np.all(f[[0, -1]] == 0.0)
        assert f.sum(axis=0) == pytest.approx(-gamma * (e_first + e_last), rel=1e-12)


def test_a_chain_end_on_a_wall_takes_the_pull_along_the_wall_only():
    """'neutral': the end next to a wall keeps the part of its end edge's pull along the wall
    (the wall takes the normal part), gamma cos(theta) towards the liquid for a contact angle
    theta: zero at 90 degrees.  Here the arc meets a horizontal wall at 90 degrees, so the
    end's pull is gamma sin(dphi/2) along the wall, the pressure's push p_l d/2 it balances."""
    R, gamma, n = 10e-3, 0.03, 21
    pos, kind, flags, side, start, index, g, mass, d = _arc_chain(R, n, np.pi / 2, gamma, wall_below=True)
    acc = np.zeros_like(pos)
    surface_energy_acceleration(pos, kind, flags, side, start, index, g, mass, 2 * d, END_NEUTRAL, False, acc)
    f = acc * mass[:, None]
    dphi = np.pi / 2 / (n - 1)
    assert f[0, 1] == pytest.approx(0.0, abs=1e-12 * gamma)            # the wall takes the normal part
    assert f[0, 0] == pytest.approx(-gamma * np.sin(dphi / 2), rel=1e-9)   # towards the liquid, along the wall
    assert np.all(f[n - 1] == 0.0)                                     # the far end (a gap) takes none
    assert np.all(f[n:] == 0.0)                                        # nothing on the wall particles


@pytest.mark.parametrize("shift", [0.0, 0.2, 0.3, 0.5])
def test_the_support_wall_normal_does_not_tilt_as_the_end_slides_along_the_wall(shift):
    """'support' (capillary_wall_normal): minus the kernel gradient summed over the wall
    particles within the support is normal to a flat lattice wall wherever the end sits
    along it (the 'near' estimate from the particles within 0.75 h_k tilts by up to ~13
    degrees between lattice positions), so the pull along the wall stays gamma sin(dphi/2)."""
    R, gamma, n = 10e-3, 0.03, 21
    pos, kind, flags, side, start, index, g, mass, d = _arc_chain(R, n, np.pi / 2, gamma, wall_below=True,
                                                                  wall_shift=shift)
    acc = np.zeros_like(pos)
    surface_energy_acceleration(pos, kind, flags, side, start, index, g, mass, 2 * d, END_NEUTRAL, True, acc)
    f = acc[0] * mass[0]
    dphi = np.pi / 2 / (n - 1)
    pull = gamma * np.array([-np.sin(dphi / 2), np.cos(dphi / 2)])     # the end edge's pull
    assert abs(np.degrees(np.arctan2(f[1], -f[0]))) < 1.0               # along the wall, within a degree
    # (a tilt of alpha would add gamma cos(dphi/2) sin(alpha) to it: 44 % of it per degree)
    assert f[0] == pytest.approx(pull[0], rel=0.05)


def test_pulled_chain_ends_are_refused_where_the_surface_meets_a_wall():
    from sphbench.cases import load_case
    from sphbench.scene_builder import build_scene
    from sphbench.solvers import registry
    from sphbench.solvers.interface import BackendOptionError

    opts = {"capillary_force": "surface-energy", "capillary_chain_ends": "pull"}
    run = load_case("slope", ["parameters.plate=0.1", "time.end=0.05"]).runs({"theta_deg": 19.5, "paper_dt": 0})[0]
    backend = registry.get("isph-numba")
    with pytest.raises(BackendOptionError, match="capillary_chain_ends = 'pull' holds only for free liquid bodies"):
        backend.resolved_options(build_scene(run, opts))      # before anything is run
    with pytest.raises(BackendOptionError, match="capillary_chain_ends = 'pull' holds only for free liquid bodies"):
        backend.run(build_scene(run, opts))
    # the default ends ('neutral': pulled at walls, not at gaps) are accepted there
    assert backend.resolved_options(build_scene(run, {"capillary_force": "surface-energy"}))["capillary_chain_ends"] == "neutral"


@pytest.mark.parametrize("case", ["drop_oscillation", "drop_at_rest", "slope", "sessile_drop"])
def test_the_default_capillary_force_is_surface_energy_with_or_without_walls(case):
    from sphbench.cases import load_case
    from sphbench.scene_builder import build_scene
    from sphbench.solvers import registry

    run = load_case(case).runs()[0]
    scene = build_scene(run, dict(run.case.backend_options.get("isph-numba", {})))
    opts = registry.get("isph-numba").resolved_options(scene)
    assert opts["capillary_force"] == "surface-energy" and opts["capillary_chain_ends"] == "neutral"
