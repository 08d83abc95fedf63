"""The hydrostatic tank against p = rho0 g (H - y), u = 0, through the whole harness.

Coarse (20 particles across the depth) so that it fits the default test run; the
case's own gates (the issue's acceptance bounds) must hold there too.
"""
import pytest
import xarray as xr

from sphbench.cases import load_case
from sphbench.runner import run_one


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    case = load_case("hydrostatic")
    run = case.runs({"resolution": 20})[0]
    return run_one(run, "isph-numba", out_dir=tmp_path_factory.mktemp("runs"), progress=False)


def test_runs_to_the_end(result):
    assert result.status == "ok", result.message
    dt = float(result.dataset["dt"][0])
    assert abs(float(result.dataset["time"][-1]) - 2.0) <= 0.5 * dt   # frames fall on whole steps


def test_gates_hold_at_coarse_resolution(result):
    failed = [g for g in result.gates if not g["passed"]]
    assert not failed, failed
    # the zero wall crossings are the kernel wall's own doing: the safety net never acted
    assert result.metrics["wall_guard_moves"] == 0
    assert {g["metric"] for g in result.gates} >= {"pressure_l2_of_time_mean", "rms_speed_over_sqrt_gH",
                                                   "max_speed_over_sqrt_gH", "surface_drift_over_H",
                                                   "wall_crossings"}


def test_result_file_holds_metrics_and_provenance(result):
    ds = xr.open_dataset(result.path)
    for name in ("pressure_l2_of_time_mean", "rms_speed_over_sqrt_gH", "wall_crossings"):
        assert ds[name].attrs["units"] == "1"
        assert float(ds[name]) == pytest.approx(result.metrics[name])
    for key in ("case", "case_sha256", "backend", "backend_version", "git_revision", "wall_time_s",
                "machine_cpu", "resolved_parameters", "steps"):
        assert key in ds.attrs
    for name, var in ds.variables.items():
        assert "units" in var.attrs, name
    ds.close()


def test_bottom_pressure_close_to_rho_g_H(result):
    # an independent look at the deepest fluid particles' time-mean pressure
    ds = result.dataset
    w = ds.isel(time=slice(len(ds.time) // 2, None))
    fluid = w["kind"].values == "fluid"
    y = w["y"].values[:, fluid].mean(axis=0)
    p = w["p"].values[:, fluid].mean(axis=0)
    H, g, rho0, d = 0.04, 9.81, 997.0, 0.04 / 20
    deep = y < 3 * d
    assert abs(p[deep].mean() / (rho0 * g * (H - y[deep].mean())) - 1) < 0.05
