"""Dam break: the surge front against Martin & Moyce (1952), mirror symmetry,
and the robust front measure."""
import numpy as np
import pytest

from sphbench.cases import load_case
from sphbench.metrics.front import bulk_mask, front_along_floor
from sphbench.reference_data import martin_moyce
from sphbench.runner import run_one
from sphbench.scene_builder import build_scene
from sphbench.solvers.isph_numba.backend import ISPHNumba

SYMMETRIC = """
[case]
name = "symmetric_collapse"
[parameters]
a = 0.05
[[geometry.fluid]]
material = "water"
origin = ["-a / 2", 0.0]
size = ["a", "2 * a"]
[[geometry.tank]]
origin = ["-3 * a", 0.0]
size = ["6 * a", "3 * a"]
[physics]
modules = ["gravity", "viscosity", "free_surface"]
[numerics]
resolution = 16
resolution_length = "a"
dt = 2.0e-4
[time]
end = 0.06
output_interval = 0.02
"""


@pytest.fixture(scope="module")
def quick_dam_break(tmp_path_factory):
    # coarse (a/dx = 20) and short (t = 0.2 s, T = 3.7): the early front
    case = load_case("dam_break", ["time.end=0.2"])
    run = case.runs({"resolution": 20})[0]
    return run_one(run, "isph-numba", out_dir=tmp_path_factory.mktemp("runs"), progress=False)


def early_front_deviation(front_T, front_Z):
    """Relative deviation of a run's front from Martin & Moyce's first five points
    (T <= 3.4: Z from 1.2 to 4.1)."""
    exp = martin_moyce.load_front("figure3")
    early = exp["T"].values <= 3.4
    Z = np.interp(exp["T"].values[early], front_T, front_Z)
    return (Z - exp["Z"].values[early]) / exp["Z"].values[early]


def early_front_is_right(rel):
    """The experiment's gate opened in finite time, so a simulation released at once leads
    early on (PySPH's WCSPH: +12 to +14 %; isph-numba at a/dx = 20: +3 to +12 %): ahead by
    at most 20 %, and never behind by more than the digitisation (5 %)."""
    return bool(np.all((rel > -0.05) & (rel < 0.20)))


def test_early_front_follows_martin_and_moyce(quick_dam_break):
    res = quick_dam_break
    assert res.status == "ok", res.message
    ds = res.dataset
    rel = early_front_deviation(ds["front_T"].values, ds["front_Z"].values)
    assert early_front_is_right(rel), rel
    # and it stays under the shallow-water (Ritter) front, an upper bound
    assert np.all(ds["front_Z"].values <= martin_moyce.ritter_front(ds["front_T"].values) + 0.05)
    # the walls hold the surge by their boundary condition (the safety net is off): nothing
    # behind a wall, and the contact gave the fluid an upward push (the floor's), recorded
    assert res.metrics["wall_crossings"] == 0
    assert res.metrics["wall_guard_moves"] == 0
    assert ds["wall_contact_impulse_y"].sum() > 0 and res.metrics["wall_contact_momentum"] > 0


def test_the_early_front_check_rejects_a_column_at_rest_and_a_late_release():
    T = np.linspace(0.0, 4.0, 81)
    assert not early_front_is_right(early_front_deviation(T, np.ones_like(T)))   # -18 % ... -76 %
    ritter = martin_moyce.ritter_front(T)
    assert not early_front_is_right(early_front_deviation(T + 0.8, ritter))      # the Ritter front, 0.8 late
    assert not early_front_is_right(early_front_deviation(T, ritter))            # and on time: too fast


def test_column_collapsing_both_ways_stays_mirror_symmetric(tmp_path):
    path = tmp_path / "symmetric_collapse.toml"
    path.write_text(SYMMETRIC)
    (run,) = load_case(str(path)).runs()
    scene = build_scene(run)
    out = ISPHNumba().run(scene)                        # 300 steps
    x0 = scene.position
    # each particle's mirror partner in the initial state
    key = {(round(x / scene.spacing * 2), round(y / scene.spacing * 2)): i for i, (x, y) in enumerate(x0)}
    partner = np.array([key[(-round(x / scene.spacing * 2), round(y / scene.spacing * 2))] for x, y in x0])
    x, y = out.frames["x"][-1], out.frames["y"][-1]
    fluid = scene.kind == 0
    moved = np.max(np.hypot(x - x0[:, 0], y - x0[:, 1])[fluid])
    assert moved > 0.5 * scene.spacing                   # the column did collapse
    err = max(np.max(np.abs(x + x[partner])), np.max(np.abs(y - y[partner])))
    assert err < 1e-9 * scene.spacing, err / scene.spacing


def test_front_ignores_a_stray_particle_and_keeps_a_thin_tongue():
    d = 1.0
    g = (np.arange(10) + 0.5) * d
    bx, by = np.meshgrid(g, g)
    x, y = bx.ravel(), by.ravel()
    # a one-particle-thick tongue, particles 2 d apart, from the block to x = 30
    tongue = np.arange(11.0, 31.0, 2.0)
    x = np.concatenate([x, tongue, [60.0]])            # and a stray drop far ahead
    y = np.concatenate([y, np.full(len(tongue), 0.5), [0.5]])
    assert front_along_floor(x, y, d) == pytest.approx(29.0 + 0.5)
    mask = bulk_mask(x, y, 2.5 * d)
    assert not mask[-1] and mask[:-1].all()
