"""The hydrostatic scene built from the case file: particle lattice, wall layers,
masses (interior summation density = rho0), wall faces, overlap refusal.

Resolution 20: H = 0.04 m, W = 2H, d = H/20 = 2 mm.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from sphbench import cli
from sphbench.cases import CASES_DIR, CaseError, load_case
from sphbench.scene_builder import build_scene
from sphbench.solvers.common.kernels import w_m4
from sphbench.solvers.interface import FLUID, WALL

HYDROSTATIC = CASES_DIR / "hydrostatic.toml"
H, W, N = 0.04, 0.08, 20
D = H / N
RHO0 = 997.0  # water, benchmarks/materials.toml


def scene_for(*overrides: str, resolution: int = N):
    (run,) = load_case(str(HYDROSTATIC), list(overrides)).runs({"resolution": resolution})
    return build_scene(run)


@pytest.fixture(scope="module")
def scene():
    return scene_for()


def summation_density(scene, indices, hk):
    """rho_a = sum_b m_b W(|r_a - r_b|) by direct summation over every particle
    within the support (the self term included), with the reference kernel w_m4."""
    pos = scene.position
    tree = cKDTree(pos)
    out = []
    for a in indices:
        rho = 0.0
        for b in tree.query_ball_point(pos[a], 2.0 * hk * (1 + 1e-9)):
            rho += scene.mass[b] * w_m4(float(np.hypot(*(pos[a] - pos[b]))), hk)
        out.append(rho)
    return np.array(out)


def test_fluid_particles_fill_the_block_on_a_lattice(scene):
    fluid = scene.position[scene.kind == FLUID]
    nx, ny = round(W / D), round(H / D)
    assert scene.n_fluid == nx * ny == 800
    assert scene.spacing == pytest.approx(D, rel=1e-15)
    # centres of the lattice cells: (i + 1/2) d from the lower-left corner
    i = (fluid[:, 0] / D) - 0.5
    j = (fluid[:, 1] / D) - 0.5
    np.testing.assert_allclose(i, np.round(i), atol=1e-9)
    np.testing.assert_allclose(j, np.round(j), atol=1e-9)
    assert sorted(set(np.round(i).astype(int))) == list(range(nx))
    assert sorted(set(np.round(j).astype(int))) == list(range(ny))
    assert np.all(scene.velocity == 0.0)
    assert np.all(scene.material == 0) and scene.materials[0].name == "water"


def test_auto_wall_layers_give_full_support(scene):
    # h = 2 d, support 2h = 4 d: 4 layers
    assert scene.numerics["wall_layers"] == 4
    walls = scene.position[scene.kind == WALL]
    layers = 4
    nx, ny = round(W / D), round(1.5 * H / D)          # tank: inner width W, wall height 1.5 H
    assert len(walls) == (nx + 2 * layers) * (ny + layers) - nx * ny
    assert walls[:, 0].min() == pytest.approx(-(layers - 0.5) * D)
    assert walls[:, 0].max() == pytest.approx(W + (layers - 0.5) * D)
    assert walls[:, 1].min() == pytest.approx(-(layers - 0.5) * D)
    assert walls[:, 1].max() == pytest.approx(1.5 * H - 0.5 * D)


@pytest.mark.parametrize("overrides, layers", [
    (('numerics.kernel_support="h"',), 2),              # support h = 2 d
    (("numerics.h_factor=1.3",), 3),                    # support 2.6 d
    (("numerics.h_factor=1.5",), 3),                    # support exactly 3 d: 3 layers, not 4
    (('geometry.wall_layers="3"',), 3),                 # explicit
])
def test_wall_layers(overrides, layers):
    assert scene_for(*overrides).numerics["wall_layers"] == layers


def test_no_fluid_particle_near_a_wall_particle(scene):
    fluid = scene.position[scene.kind == FLUID]
    walls = scene.position[scene.kind == WALL]
    dist = np.sqrt(((fluid[:, None, :] - walls[None, :, :]) ** 2).sum(axis=-1)).min(axis=1)
    assert dist.min() > 0.5 * D
    assert dist.min() == pytest.approx(D)               # the wall continues the lattice


@pytest.mark.parametrize("support", ["2h", "h"])
def test_masses_give_rho0_wherever_the_kernel_is_full(support):
    """Every fluid particle more than a support radius below the free surface
    (next to a wall too, thanks to the wall layers) has summation density rho0."""
    scene = scene_for(f'numerics.kernel_support="{support}"')
    hk = 2.0 * D if support == "2h" else 1.0 * D       # h = 2 d; kernel scale h or h/2
    fluid = np.flatnonzero(scene.kind == FLUID)
    deep = fluid[scene.position[fluid, 1] < H - 2.0 * hk]
    assert len(deep) == 40 * (N - (4 if support == "2h" else 2))
    interior = deep[(scene.position[deep, 0] > 2 * hk) & (scene.position[deep, 0] < W - 2 * hk)
                    & (scene.position[deep, 1] > 2 * hk)]
    assert len(interior) > 0
    rho = summation_density(scene, deep, hk)
    np.testing.assert_allclose(rho / RHO0, 1.0, rtol=0, atol=1e-12)
    # the masses are uniform; the surface row sees a truncated kernel
    assert np.ptp(scene.mass) == 0.0
    top = fluid[np.argmin(np.hypot(scene.position[fluid, 0] - W / 2, scene.position[fluid, 1] - H))]
    assert summation_density(scene, [top], hk)[0] < 0.9 * RHO0


def test_wall_faces(scene):
    faces = {w.name: w for w in scene.walls}
    assert set(faces) == {"tank: left", "tank: bottom", "tank: right"}
    hw = 1.5 * H
    left, bottom, right = faces["tank: left"], faces["tank: bottom"], faces["tank: right"]
    assert (left.start, left.end, left.normal) == ((0.0, 0.0), (0.0, pytest.approx(hw)), (1.0, 0.0))
    assert (bottom.start, bottom.end, bottom.normal) == ((0.0, 0.0), (pytest.approx(W), 0.0), (0.0, 1.0))
    assert (right.start, right.end, right.normal) == ((pytest.approx(W), 0.0), (pytest.approx(W), pytest.approx(hw)),
                                                      (-1.0, 0.0))
    # every fluid particle is on the inner side of every face
    fluid = scene.position[scene.kind == FLUID]
    for w in scene.walls:
        assert np.all((fluid - np.array(w.start)) @ np.array(w.normal) > 0)


def test_scene_schedule_and_physics(scene):
    assert scene.case == "hydrostatic[resolution=20]"
    assert scene.gravity == (0.0, -9.81)
    assert scene.physics == frozenset({"gravity", "viscosity", "free_surface"})
    assert scene.end_time == 2.0
    assert len(scene.output_times) == 101
    assert scene.output_times[0] == 0.0 and scene.output_times[-1] == pytest.approx(2.0, rel=1e-15)
    np.testing.assert_allclose(np.diff(scene.output_times), 0.02, rtol=1e-12)
    assert scene.numerics["gravity_ramp_time"] == 0.5
    assert scene.numerics["dt"] == pytest.approx(0.125 * 0.002 / (9.81 * 0.04) ** 0.5)   # 0.125 d / sqrt(g H)
    lo_x, hi_x, lo_y, hi_y = scene.bounds
    assert lo_x < scene.position[:, 0].min() and hi_x > scene.position[:, 0].max()
    assert lo_y < scene.position[:, 1].min() and hi_y > scene.position[:, 1].max()
    assert scene_for('physics.modules=["viscosity"]').gravity == (0.0, 0.0)


def test_fluid_block_overlapping_the_tank_wall_is_refused(tmp_path):
    text = HYDROSTATIC.read_text()
    old = 'origin = [0.0, 0.0]\nsize = ["W", "H"]'
    assert text.count(old) == 1
    path = tmp_path / "overlap.toml"
    path.write_text(text.replace(old, 'origin = ["-2 * H / 20", 0.0]\nsize = ["W", "H"]'))
    (run,) = load_case(str(path)).runs({"resolution": N})
    with pytest.raises(CaseError) as exc:
        build_scene(run)
    # shifted 2 d left: its first 2 columns (x = -1.5 d, -0.5 d) would sit on left-wall particles
    assert str(exc.value).startswith(f"{path}: [[geometry.fluid]] #1 ('water'): the block x in [-0.004, 0.076] m, "
                                     "y in [0, 0.04] m is not inside any tank (tank: x in [0, 0.08] m, y >= 0 m)"), exc.value


@pytest.mark.parametrize("origin", ['["-3 * W", 0.0]', '["3 * W", 0.0]', '[0.0, "-2 * H"]'])
def test_fluid_block_outside_the_tank_is_refused_before_anything_runs(tmp_path, capsys, origin):
    """A block beside the tank or under its floor would fall freely and report metrics."""
    text = HYDROSTATIC.read_text()
    old = 'origin = [0.0, 0.0]\nsize = ["W", "H"]'
    path = tmp_path / "outside.toml"
    path.write_text(text.replace(old, f'origin = {origin}\nsize = ["W", "H"]'))
    assert cli.main(["validate", str(path)]) == cli.EXIT_INPUT
    err = capsys.readouterr().err
    assert err.startswith(f"sphbench: error: {path}: [[geometry.fluid]] #1") and "is not inside any tank" in err
    assert err.count("\n") == 1


def test_wall_block_inside_the_fluid_is_refused(tmp_path):
    text = HYDROSTATIC.read_text() + '\n[[geometry.wall]]\nname = "post"\norigin = [0.03, 0.0]\nsize = [0.01, 0.01]\n'
    path = tmp_path / "post.toml"
    path.write_text(text)
    (run,) = load_case(str(path)).runs({"resolution": N})
    with pytest.raises(CaseError) as exc:
        build_scene(run)
    # the post is a 5 x 5 block of the same lattice: 25 fluid particles sit on it
    assert str(exc.value) == (f"{path}: [geometry]: 25 fluid particles overlap wall particles; "
                              "fluid blocks must lie inside the tank/walls")


def test_half_ellipse_block_is_the_upper_half_disc_on_its_bottom_edge():
    from sphbench.cases import load_case
    from sphbench.scene_builder import build_scene

    run = load_case("sessile_drop").runs({"resolution": 10})[0]
    scene = build_scene(run)
    fluid = scene.position[scene.kind == 0]
    d, R0 = scene.spacing, 5.0e-3
    assert np.all(fluid[:, 1] > 0) and fluid[:, 1].min() == pytest.approx(0.5 * d)
    assert np.all(np.hypot(fluid[:, 0], fluid[:, 1]) <= R0 + 1e-12)
    # mirror-symmetric about x = 0, and the area of a half-disc to the lattice's accuracy
    assert np.allclose(np.sort(fluid[:, 0]), np.sort(-fluid[:, 0]))
    assert len(fluid) * d * d == pytest.approx(0.5 * np.pi * R0 ** 2, rel=0.03)
    # the wall below it: its top row half a spacing under y = 0
    walls = scene.position[scene.kind != 0]
    assert walls[:, 1].max() == pytest.approx(-0.5 * d)
