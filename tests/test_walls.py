"""Walls: the crossing count of the metrics, the safety net and the wall-contact constraint,
each on a hand-built scene where the answer is known by geometry."""
import json

import numpy as np
import pytest
import xarray as xr

from sphbench.metrics.common import wall_crossings
from sphbench.solvers.common.kernels import SIGMA_2D, m4_shape
from sphbench.solvers.common.neighbours import build_list
from sphbench.solvers.common.wall_contact import contact_acceleration, project_wall_contact
from sphbench.solvers.common.walls import keep_off_wall_faces
from sphbench.solvers.interface import FLUID, WALL

D = 1.0e-3          # spacing [m]
HK = 2.0 * D        # kernel scale (support 2 h_k = 4 d)
LAYERS = 4
RHO0 = 1000.0
FLOOR = np.array([[-0.02, 0.0, 0.02, 0.0, 0.0, 1.0]])     # y = 0 from x = -2 cm to 2 cm, normal +y


def _floor_scene(fluid_xy, corner=False):
    """Wall particles of a floor (y < 0: LAYERS rows at -d/2, -3d/2, ...) over |x| < 2 cm, and
    with ``corner`` a left wall (x < 0) too; then the fluid particles given."""
    xs = np.arange(-20, 20) * D + 0.5 * D
    ys = -(np.arange(LAYERS) + 0.5) * D
    wx, wy = np.meshgrid(xs, ys)
    walls = np.column_stack([wx.ravel(), wy.ravel()])
    if corner:
        cx, cy = np.meshgrid(-(np.arange(LAYERS) + 0.5) * D, np.arange(0, 20) * D + 0.5 * D)
        walls = np.vstack([walls[walls[:, 0] < 0.02], np.column_stack([cx.ravel(), cy.ravel()])])
    pos = np.vstack([walls, np.asarray(fluid_xy, float).reshape(-1, 2)])
    kind = np.full(len(pos), WALL, np.int8)
    kind[len(walls):] = FLUID
    mass = np.full(len(pos), RHO0 * D * D)
    return np.ascontiguousarray(pos), kind, mass, np.full(len(pos), RHO0)


def _wall_share(pos, kind, mass, i):
    r = np.hypot(*(pos[kind == WALL] - pos[i]).T)
    return SIGMA_2D / HK ** 2 * np.sum(mass[kind == WALL] * np.array([m4_shape(q) for q in r / HK])) / RHO0


# ---------------------------------------------------------------- the metric

def _dataset(xy_frames, walls, kind):
    xy = np.asarray(xy_frames, float)
    return xr.Dataset(
        {"x": (("time", "particle"), xy[..., 0]), "y": (("time", "particle"), xy[..., 1]),
         "kind": ("particle", np.asarray(kind, np.int8))},
        attrs={"walls": json.dumps(walls), "spacing_m": D,
               "resolved_parameters": json.dumps({"geometry": {"wall_layers": LAYERS}})})


FLOOR_FACE = [{"name": "floor", "start": [-0.02, 0.0], "end": [0.02, 0.0], "normal": [0.0, 1.0]}]


@pytest.mark.parametrize("y, counted", [(0.1 * D, 0), (-0.01 * D, 1), (-3.9 * D, 1), (-4.1 * D, 0)])
def test_wall_crossings_counts_a_particle_behind_the_face_within_the_wall(y, counted):
    """Behind the face (up to the wall's thickness, 4 d here) counts; in front of it or
    beyond the wall block does not."""
    ds = _dataset([[[0.0, 0.5 * D], [0.001, 0.5 * D]], [[0.0, y], [0.001, 0.5 * D]]], FLOOR_FACE, [FLUID, FLUID])
    assert wall_crossings(ds) == counted


def test_wall_crossings_ignores_a_particle_past_the_end_of_the_face():
    ds = _dataset([[[0.03, -0.5 * D]]], FLOOR_FACE, [FLUID])
    assert wall_crossings(ds) == 0
    ds = _dataset([[[0.019, -0.5 * D]]], FLOOR_FACE, [FLUID])
    assert wall_crossings(ds) == 1


# ---------------------------------------------------------------- the safety net

def test_keep_off_wall_faces_moves_only_what_is_too_close():
    pos = np.array([[0.0, 0.1 * D], [0.005, -0.5 * D], [0.01, 0.3 * D], [0.03, 0.1 * D]])
    rows = np.arange(4, dtype=np.int32)
    moved = keep_off_wall_faces(pos, rows, FLOOR, 0.25 * D, 4 * D)
    assert moved == 2
    np.testing.assert_allclose(pos[:2, 1], 0.25 * D)
    np.testing.assert_allclose(pos[:2, 0], [0.0, 0.005])
    np.testing.assert_allclose(pos[2:], [[0.01, 0.3 * D], [0.03, 0.1 * D]])   # far enough; past the face's end


# ---------------------------------------------------------------- the contact constraint

def _project(pos, kind, mass, rho0, contact, passes, faces=FLOOR):
    nl = build_list(pos, kind, 2.0 * HK + 0.5 * D)
    log = []
    for _ in range(passes):
        log.append(project_wall_contact(pos, mass, kind, rho0, nl.fluid, nl.start, nl.index, HK, faces,
                                        contact, LAYERS * D, 0.01))
    return log


LEFT = np.array([[0.0, 0.02, 0.0, 0.0, 1.0, 0.0]])       # x = 0 from y = 2 cm down to 0, normal +x


@pytest.mark.parametrize("y0", [0.2 * D, 0.0, -0.3 * D])
def test_contact_puts_a_particle_back_at_the_contact_distance(y0):
    """A lone particle (no fluid to press it: the thin-film case) at 0.2 d, on the face and
    behind it: Newton steps on the wall's density share take it to the contact distance,
    straight up (x = 0 is a mirror line of the wall lattice; elsewhere the lattice's corrugation
    moves it sideways by 4e-4 d), and the momentum returned is its mass times the displacement."""
    pos, kind, mass, rho0 = _floor_scene([[0.0, y0], [0.0103, y0]])
    i = len(pos) - 2
    before = pos.copy()
    log = _project(pos, kind, mass, rho0, 0.4 * D, 6)
    assert log[0][0] > 0.01 and log[0][1] == 2 and log[0][4] == 2   # violated, over the tolerance, moved
    # at the contact distance within the tolerance; from behind the face the first Newton step
    # (rho_w is concave there) overshoots, by 0.013 d from -0.3 d: never a fling
    assert np.all(pos[i:, 1] > 0.39 * D) and np.all(pos[i:, 1] < 0.42 * D)
    assert abs(pos[i, 0] - before[i, 0]) < 1e-9 * D
    assert abs(pos[i + 1, 0] - before[i + 1, 0]) < 1e-3 * D
    total = np.sum([entry[3] for entry in log])
    assert total == pytest.approx(np.sum(mass[i:] * (pos[i:, 1] - before[i:, 1])), rel=1e-9)
    assert log[-1][0] < 1e-6                                          # converged


def test_contact_leaves_alone_a_particle_beyond_the_contact_distance():
    pos, kind, mass, rho0 = _floor_scene([[0.0, 0.45 * D], [0.01, 3.0 * D]])
    ref = pos.copy()
    (cmax, over, jx, jy, moved), = _project(pos, kind, mass, rho0, 0.4 * D, 1)
    assert (cmax, over, jx, jy, moved) == (0.0, 0, 0.0, 0.0, 0)
    np.testing.assert_array_equal(pos, ref)


def test_contact_in_a_corner_pushes_out_of_both_faces_only_when_too_close():
    """A corner of floor and left wall: at (d/2, d/2) the wall's share is 0.55 rho0 against
    0.33 on a flat wall, yet the particle is where a lattice puts it and is not moved; at
    (0.2 d, 0.2 d) it is moved out of both faces."""
    faces = np.vstack([FLOOR, LEFT])
    pos, kind, mass, rho0 = _floor_scene([[0.5 * D, 0.5 * D]], corner=True)
    assert _wall_share(pos, kind, mass, len(pos) - 1) > 0.5
    ref = pos.copy()
    _project(pos, kind, mass, rho0, 0.4 * D, 1, faces)
    np.testing.assert_array_equal(pos, ref)
    pos, kind, mass, rho0 = _floor_scene([[0.2 * D, 0.2 * D]], corner=True)
    _project(pos, kind, mass, rho0, 0.4 * D, 8, faces)
    assert pos[-1, 0] > 0.35 * D and pos[-1, 1] > 0.35 * D


def test_contact_pressure_pushes_along_the_normal_with_the_equation_of_state_stiffness():
    """The penalty of weakly compressible SPH: a = -c^2 C grad rho_w / rho0, i.e. up, of size
    c^2 C |d rho_w / dy| / rho0 (the derivative checked by finite differences); nothing
    beyond the contact distance."""
    c = 20.0
    pos, kind, mass, rho0 = _floor_scene([[0.0, 0.2 * D], [0.01, 0.6 * D]])
    i = len(pos) - 2
    nl = build_list(pos, kind, 2.0 * HK + 0.5 * D)
    acc = np.zeros_like(pos)
    cmax, pushed, fx, fy = contact_acceleration(pos, mass, kind, rho0, nl.fluid, nl.start, nl.index, HK, FLOOR,
                                                0.4 * D, LAYERS * D, c * c, acc)
    share = _wall_share(pos, kind, mass, i)
    up = pos.copy()
    up[i, 1] = 0.4 * D
    C = share - _wall_share(up, kind, mass, i)
    assert cmax == pytest.approx(C, rel=1e-9) and pushed == 1
    eps = 1e-4 * D
    plus, minus = pos.copy(), pos.copy()
    plus[i, 1] += eps
    minus[i, 1] -= eps
    slope = (_wall_share(plus, kind, mass, i) - _wall_share(minus, kind, mass, i)) / (2 * eps) * RHO0
    assert acc[i, 1] == pytest.approx(-c * c * C * slope / RHO0, rel=1e-5)
    assert abs(acc[i, 0]) < 1e-9 * abs(acc[i, 1])
    assert np.all(acc[i + 1] == 0.0)
    assert fy == pytest.approx(mass[i] * acc[i, 1], rel=1e-12) and fx == pytest.approx(mass[i] * acc[i, 0], abs=1e-12)
