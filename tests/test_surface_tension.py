"""Surface tension: the curvature fit on sampled arcs of known radius, the
surface layer on a lattice disc, and the Laplace acceleration's direction."""
import math

import numpy as np
import pytest

from sphbench.solvers.common.neighbours import build_neighbour_list
from sphbench.solvers.common.surface_tension import (fit_curvature, laplace_acceleration,
                                                     surface_curvature, surface_layer)
from sphbench.solvers.interface import FLUID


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
    surface_layer(pos, kind, start, index, hk, 0.15 * d, flags, normal)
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
