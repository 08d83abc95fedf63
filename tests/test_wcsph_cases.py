"""wcsph-numba through the whole harness on the real case files, coarse enough for the
default test run: the hydrostatic tank within the case's gates, the dam-break front
against Martin & Moyce within the case's gate, and the slope with surface tension."""
import numpy as np
import pytest

from sphbench.cases import load_case
from sphbench.reference_data import martin_moyce
from sphbench.runner import run_one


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


def test_dam_break_front_within_the_case_gate(dam_break):
    res = dam_break
    assert res.status == "ok", res.message
    gates = {g["metric"]: g for g in res.gates}
    for metric in ("front_rms_rel_dev", "front_points_compared", "wall_crossings"):
        assert gates[metric]["passed"], gates[metric]
    # the surge stays under the shallow-water (Ritter) front, an upper bound
    ds = res.dataset
    assert np.all(ds["front_Z"].values <= martin_moyce.ritter_front(ds["front_T"].values) + 0.05)


def test_slope_with_surface_tension_moves_downslope_and_stays_on_the_plate(tmp_path):
    # d = 1 mm, 0.1 s: the release front advances, nothing crosses the plate, and the
    # surface-tension module ran (curvature written, capillary limit among the criteria)
    case = load_case("slope", ["time.end=0.1", "time.output_interval=0.025", "metrics.fit_window=[0.05,0.1]"])
    run = case.runs({"resolution": 10, "theta_deg": 19.5, "paper_dt": 0})[0]
    res = run_one(run, "wcsph-numba", out_dir=tmp_path, progress=False)
    assert res.status == "ok", res.message
    ds = res.dataset
    fluid = ds["kind"].values == 0
    assert ds["y"].values[:, fluid].min() > 0.0
    assert res.metrics["wall_crossings"] == 0
    front = ds["x"].values[:, fluid].max(axis=1)
    assert np.all(np.diff(front) > 0) and front[-1] > front[0] + 0.005
    assert "curvature" in ds and np.abs(ds["curvature"].values[-1, fluid]).max() > 0
    assert np.isfinite(float(ds.attrs["info_dt_binding_share_capillary"]))
