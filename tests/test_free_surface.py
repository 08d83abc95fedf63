"""Surface detection by the centroid offset (seed eq. 10) on lattices whose surface is known."""
import numpy as np
import pytest

from sphbench.solvers.common.free_surface import centroid_offset, flag_surface
from sphbench.solvers.common.kernels import kernel_scale
from sphbench.solvers.common.neighbours import build_neighbour_list, fluid_rows


def square_patch(n=20, d=1.0):
    g = (np.arange(n) + 0.5) * d
    x, y = np.meshgrid(g, g)
    pos = np.column_stack([x.ravel(), y.ravel()])
    layer = np.minimum.reduce([x.ravel(), y.ravel(), n * d - x.ravel(), n * d - y.ravel()]) / d - 0.5
    return pos, np.round(layer).astype(int)


def flags(pos, kind, hk, threshold):
    start, index = build_neighbour_list(pos, kind, 2 * hk)
    off = np.zeros(len(pos))
    centroid_offset(pos, fluid_rows(kind), start, index, hk, off)
    out = np.zeros(len(pos), np.int8)
    flag_surface(off, kind, threshold, out)
    return out.astype(bool), off


@pytest.mark.parametrize("support, threshold", [
    ("h", 0.15),    # the seed's threshold with support radius h = 2d
    ("2h", 0.4),    # support radius 2h = 4d: the second layer's offset is 0.2-0.29 d
])
def test_square_patch_flags_exactly_the_edge_layer(support, threshold):
    d = 1.0
    pos, layer = square_patch(d=d)
    kind = np.zeros(len(pos), np.int8)
    surf, _ = flags(pos, kind, kernel_scale(2.0 * d, support), threshold * d)
    assert np.array_equal(surf, layer == 0)


def test_seed_threshold_with_support_2h_flags_two_layers():
    # documents why the seed's 0.15 d suggests its support radius is h, not 2h
    pos, layer = square_patch()
    kind = np.zeros(len(pos), np.int8)
    surf, off = flags(pos, kind, kernel_scale(2.0, "2h"), 0.15)
    assert np.array_equal(surf, layer <= 1)
    assert 0.15 < off[layer == 1].min() and off[layer == 2].max() < 0.15


def test_particle_against_a_wall_is_not_surface():
    # a fluid block filling the lower half of a box of wall particles: only its top layer is surface
    d = 1.0
    n, layers = 20, 4
    g = (np.arange(-layers, n + layers) + 0.5) * d
    x, y = np.meshgrid(g, g)
    pts = np.column_stack([x.ravel(), y.ravel()])
    inside = (pts[:, 0] > 0) & (pts[:, 0] < n) & (pts[:, 1] > 0)
    fluid = inside & (pts[:, 1] < n / 2)
    wall = ~inside
    keep = fluid | wall
    pos = pts[keep]
    kind = np.where(wall[keep], 1, 0).astype(np.int8)
    surf, _ = flags(pos, kind, kernel_scale(2.0, "h"), 0.15)
    top = (kind == 0) & (pos[:, 1] > n / 2 - d)
    assert np.array_equal(surf, top)
