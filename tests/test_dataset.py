"""Result datasets: layout, units, netCDF round trip and atomic writing."""
from __future__ import annotations

import json
import os

import numpy as np
import pytest
import xarray as xr

from sphbench.dataset import add_metrics, is_kind, kind_codes, metric_names, to_dataset, write_atomic
from sphbench.solvers.interface import FLUID, WALL, Material, RunOutput, Scene, Wall

WATER = Material(name="water", density=997.0, kinematic_viscosity=0.867e-6, citation="test")


def make_scene() -> Scene:
    pos = np.array([[0.5, 0.5], [1.5, 0.5], [0.5, -0.5], [1.5, -0.5]]) * 1e-3
    return Scene(
        case="toy[resolution=2]", position=pos, velocity=np.zeros_like(pos), mass=np.full(4, 1e-3),
        kind=np.array([FLUID, FLUID, WALL, WALL], np.int8), material=np.zeros(4, np.int32),
        materials=(WATER,), physics=frozenset({"gravity"}), gravity=(0.0, -9.81), spacing=1e-3,
        end_time=0.02, output_times=np.array([0.0, 0.01, 0.02]), numerics={"dt": 5e-3},
        walls=(Wall("tank: bottom", (0.0, 0.0), (2e-3, 0.0), (0.0, 1.0)),),
    )


def make_output(scene: Scene) -> RunOutput:
    rng = np.random.default_rng(1)
    t = scene.output_times
    n = scene.n_particles
    frames = {
        "x": scene.position[:, 0] + rng.normal(0, 1e-6, (len(t), n)),
        "y": scene.position[:, 1] - 0.5 * 9.81 * t[:, None] ** 2 * (scene.kind == FLUID),
        "u": rng.normal(0, 1e-3, (len(t), n)),
        "v": -9.81 * t[:, None] * (scene.kind == FLUID),
        "p": rng.uniform(0, 400, (len(t), n)),
        "rho": 997.0 + rng.normal(0, 1, (len(t), n)),
        "is_surface": np.tile([1.0, 1.0, 0.0, 0.0], (len(t), 1)),
        "custom_field": np.ones((len(t), n)),     # not in FRAME_VARIABLES: units "1", long_name its name
    }
    steps = np.arange(1, 5) * 5e-3
    diagnostics = {"dt": np.full(4, 5e-3), "correction_iterations": np.array([3, 2, 2, 1]),
                   "max_density_error": np.array([1e-3, 5e-4, 4e-4, 2e-4])}
    return RunOutput(frame_times=t.copy(), frames=frames, step_times=steps, diagnostics=diagnostics,
                     info={"steps": 4, "mean_correction_iterations": 2.0, "binding_dt_criterion": "cfl"})


ATTRS = {
    "case": "toy", "case_sha256": "0" * 64, "backend": "fake", "backend_version": "1.0",
    "wall_time_s": 0.125, "steps": 4, "resolved_parameters": {"numerics": {"dt": 5e-3}, "sweep": [1, 2]},
    "physics_modules": ["gravity"], "converged": True,
}


@pytest.fixture
def ds():
    scene = make_scene()
    out = make_output(scene)
    ds = to_dataset(scene, out, ATTRS)
    add_metrics(ds, {"pressure_l2": (0.0125, "1", "relative L2 pressure error"),
                     "max_speed": (0.5, "m s-1", "largest speed")})
    return ds


def test_dimensions_and_layout(ds):
    assert dict(ds.sizes) == {"time": 3, "particle": 4, "step": 4}
    for name in ("x", "y", "u", "v", "p", "rho", "is_surface", "custom_field"):
        assert ds[name].dims == ("time", "particle")
    for name in ("kind", "material", "mass"):
        assert ds[name].dims == ("particle",)
    assert "kind" in ds.coords
    for name in ("dt", "correction_iterations", "max_density_error"):
        assert ds[name].dims == ("step",)
    assert set(ds.coords) == {"time", "step_time", "kind"}
    assert ds["step_time"].dims == ("step",)
    np.testing.assert_array_equal(ds["time"], [0.0, 0.01, 0.02])
    np.testing.assert_array_equal(ds["kind"], ["fluid", "fluid", "wall", "wall"])
    # the idiom the coordinate is for, and the codes the solvers use
    assert ds.where(ds.kind == "fluid", drop=True).sizes["particle"] == 2
    np.testing.assert_array_equal(kind_codes(ds), [FLUID, FLUID, WALL, WALL])
    np.testing.assert_array_equal(is_kind(ds, "wall"), [False, False, True, True])
    assert ds["material"].attrs["materials"] == "water"
    assert metric_names(ds) == ["pressure_l2", "max_speed"]
    assert ds["pressure_l2"].dims == () and float(ds["pressure_l2"]) == 0.0125


def test_every_variable_and_coordinate_has_units_and_long_name(ds):
    for name, var in {**ds.data_vars, **ds.coords}.items():
        assert isinstance(var.attrs.get("units"), str), name
        assert var.attrs.get("long_name"), name
    assert ds["p"].attrs == {"units": "Pa", "long_name": "physical pressure (gauge, 0 at the free surface)"}
    assert ds["x"].attrs["units"] == "m" and ds["u"].attrs["units"] == "m s-1"
    assert ds["mass"].attrs["units"] == "kg m-1"
    assert ds["dt"].attrs["units"] == "s" and ds["time"].attrs["units"] == "s"
    assert ds["custom_field"].attrs == {"units": "1", "long_name": "custom_field"}
    assert ds["max_speed"].attrs == {"units": "m s-1", "long_name": "largest speed", "metric": 1}


def test_attributes_are_netcdf_types(ds):
    assert ds.attrs["case"] == "toy" and ds.attrs["wall_time_s"] == 0.125 and ds.attrs["steps"] == 4
    assert ds.attrs["converged"] == 1                    # booleans as integers
    assert json.loads(ds.attrs["resolved_parameters"]) == ATTRS["resolved_parameters"]
    assert json.loads(ds.attrs["physics_modules"]) == ["gravity"]
    assert ds.attrs["info_steps"] == 4 and ds.attrs["info_binding_dt_criterion"] == "cfl"


def test_frames_are_not_altered():
    scene = make_scene()
    out = make_output(scene)
    ds = to_dataset(scene, out, {})
    for name, arr in out.frames.items():
        np.testing.assert_array_equal(ds[name].values, arr)
    for name, arr in out.diagnostics.items():
        np.testing.assert_array_equal(ds[name].values, arr)
    np.testing.assert_array_equal(ds["mass"].values, scene.mass)


def test_netcdf_round_trip(ds, tmp_path):
    path = write_atomic(ds, tmp_path / "sub" / "result.nc")
    assert path == tmp_path / "sub" / "result.nc" and path.is_file()
    with xr.open_dataset(path) as back:
        back.load()
    xr.testing.assert_identical(back, ds)                # values, dims, coords and all attrs
    for name in ds.variables:
        assert back[name].dtype == ds[name].dtype, name
        assert back[name].attrs == ds[name].attrs, name
    assert back.attrs == ds.attrs
    assert os.listdir(tmp_path / "sub") == ["result.nc"]


def test_write_atomic_replaces_an_existing_file(ds, tmp_path):
    path = tmp_path / "result.nc"
    path.write_bytes(b"old")
    write_atomic(ds, path)
    with xr.open_dataset(path) as back:
        assert back.attrs["case"] == "toy"
    assert os.listdir(tmp_path) == ["result.nc"]


@pytest.mark.parametrize("existing", [False, True])
def test_failed_write_leaves_no_partial_file(ds, tmp_path, monkeypatch, existing):
    path = tmp_path / "result.nc"
    if existing:
        path.write_bytes(b"previous result")
    seen = []

    def broken_to_netcdf(self, target, *args, **kwargs):
        seen.append(target)
        with open(target, "wb") as f:                   # half a file, then the disk fills up
            f.write(b"\x89HDF\r\n\x1a\n" + b"\0" * 100)
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", broken_to_netcdf)
    with pytest.raises(OSError, match="No space left on device"):
        write_atomic(ds, path)
    assert len(seen) == 1
    tmp = os.path.basename(seen[0])
    assert tmp.startswith(".result.nc.") and tmp.endswith(".tmp")
    assert os.path.dirname(seen[0]) == str(tmp_path)    # same folder: the rename is atomic
    if existing:
        assert path.read_bytes() == b"previous result"   # the old result is untouched
        assert os.listdir(tmp_path) == ["result.nc"]
    else:
        assert not path.exists()
        assert os.listdir(tmp_path) == []


def test_interrupted_write_leaves_no_partial_file(ds, tmp_path, monkeypatch):
    def interrupted(self, target, *args, **kwargs):
        open(target, "wb").close()
        raise KeyboardInterrupt

    monkeypatch.setattr(xr.Dataset, "to_netcdf", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_atomic(ds, tmp_path / "result.nc")
    assert os.listdir(tmp_path) == []
