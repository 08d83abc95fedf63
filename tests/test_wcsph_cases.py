"""wcsph-numba through the whole harness on the real case files, coarse enough for the
default test run: the hydrostatic tank within the case's gates, the dam-break front
against Martin & Moyce (the case's gate bound), and the slope with surface tension
(through the unregistered subclass that declares it)."""
import dataclasses

import numpy as np
import pytest

from sphbench.cases import load_case
from sphbench.reference_data import martin_moyce
from sphbench.dataset import to_dataset
from sphbench.metrics.common import wall_crossings
from sphbench.runner import run_one
from sphbench.scene_builder import build_scene
from sphbench.solvers.wcsph_numba.backend import WCSPHNumba, WCSPHNumbaSurfaceTension


@pytest.fixture(scope="module")
def hydrostatic(tmp_path_factory):
    run = load_case("hydrostatic").runs({"resolution": 10})[0]
    return run_one(run, "wcsph-numba", out_dir=tmp_path_factory.mktemp("runs"), progress=False)


def test_hydrostatic_tank_within_the_case_gates(hydrostatic):
    res = hydrostatic
    assert res.status == "ok", res.message
    failed = [g for g in res.gates if not g["passed"]]
    assert not failed, failed
    assert res.metrics["wall_guard_moves"] == 0          # the walls held alone: the safety net never acted
    # the EOS pressure of a column at rest: within 1 % of rho0 g (H - y) in the mean
    assert res.metrics["pressure_l2_of_time_mean"] < 0.01
    ds = res.dataset
    assert np.all(np.diff(ds["time"].values) > 0) and float(ds["time"][-1]) == 2.0   # frames exactly on time
    assert ds.attrs["info_binding_dt_criterion"] == "cfl"


@pytest.fixture(scope="module")
def dam_break(tmp_path_factory):
    run = load_case("dam_break").runs({"resolution": 10})[0]
    return run_one(run, "wcsph-numba", out_dir=tmp_path_factory.mktemp("runs"), progress=False)


def test_dam_break_front_follows_martin_and_moyce_at_coarse_resolution(dam_break):
    # a/dx = 10 (the default run's budget): the case's gate bound, 15 %, on every
    # experimental point up to T = 5.7.  Later the surge is a film one or two particles
    # thick at this resolution and stalls (measured: -16 % at T = 6.8 down to -57 % at
    # 9.2); the full gate (all 15 points) is checked at a/dx = 20 below (opt-in: ~2 min)
    # and was measured at 20 and 40 (docs in the issue note).
    res = dam_break
    assert res.status == "ok", res.message
    ds = res.dataset
    exp = martin_moyce.load_front("figure3")
    early = exp["T"].values <= 5.7
    Z = np.interp(exp["T"].values[early], ds["front_T"].values, ds["front_Z"].values)
    rel = (Z - exp["Z"].values[early]) / exp["Z"].values[early]
    assert early.sum() >= 9 and np.all(np.abs(rel) < 0.15), rel
    assert res.metrics["wall_crossings"] == 0
    # the surge stays under the shallow-water (Ritter) front, an upper bound
    assert np.all(ds["front_Z"].values <= martin_moyce.ritter_front(ds["front_T"].values) + 0.05)


def test_dam_break_front_within_the_case_gate_at_20(tmp_path):
    # (was opt-in at about 2 min; 5 s on two cores since the speed work)
    run = load_case("dam_break").runs({"resolution": 20})[0]
    res = run_one(run, "wcsph-numba", out_dir=tmp_path, progress=False)
    assert res.status == "ok", res.message
    failed = [g for g in res.gates if not g["passed"]]
    assert not failed, failed


def test_slope_with_surface_tension_moves_downslope_and_stays_on_the_plate():
    # d = 1 mm, 0.1 s: the release front advances, nothing crosses the plate, and the
    # surface-tension module ran (curvature written, capillary limit among the criteria)
    case = load_case("slope", ["time.end=0.1", "time.output_interval=0.025", "metrics.fit_window=[0.05,0.1]"])
    run = case.runs({"resolution": 10, "theta_deg": 19.5, "paper_dt": 0})[0]
    assert "surface_tension" not in WCSPHNumba.supports       # declared only by the (unregistered) subclass
    scene = build_scene(run, {})
    out = WCSPHNumbaSurfaceTension().run(scene)
    ds = to_dataset(scene, out, {"walls": [dataclasses.asdict(w) for w in scene.walls], "spacing_m": scene.spacing})
    fluid = ds["kind"].values == "fluid"
    assert ds["y"].values[:, fluid].min() > 0.0
    assert wall_crossings(ds) == 0
    front = ds["x"].values[:, fluid].max(axis=1)
    assert np.all(np.diff(front) > 0) and front[-1] > front[0] + 0.005
    assert "curvature" in ds and np.abs(ds["curvature"].values[-1, fluid]).max() > 0
    assert np.isfinite(out.info["dt_binding_share_capillary"])
