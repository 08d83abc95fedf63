"""A backend's :class:`RunOutput` as an ``xarray.Dataset``, and atomic netCDF writing.

Layout of every result file:

* dimensions ``time`` (output frames), ``particle``, ``step`` (time steps);
* frame variables (``x``, ``y``, ``u``, ``v``, ``p``, ``rho``, ...) on
  (time, particle); the coordinate ``kind`` ("fluid" or "wall") and the particle constants
  ``material``, ``mass`` on (particle), so that ``ds.where(ds.kind == "fluid")`` reads as it
  means; per-step diagnostics on (step) with coordinate ``step_time``;
* metrics as scalar variables named after the metric (units, long_name);
* provenance as global attributes: case, case file and its sha256, resolved
  parameters (JSON), backend name/version/options, git revision, machine,
  versions, wall time, steps, status.
Every variable carries ``units`` and ``long_name``.
"""
from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np
import xarray as xr

from sphbench.solvers.interface import FLUID, FRAME_VARIABLES, STEP_DIAGNOSTICS, WALL, Material, RunOutput, Scene

#: the names of the particle kinds in a result, by the solvers' kind code
KIND_NAMES = {FLUID: "fluid", WALL: "wall"}


def _attr_value(v):
    if isinstance(v, (bool, np.bool_)):
        return int(v)
    if isinstance(v, (int, float, str, np.integer, np.floating)):
        return v
    return json.dumps(v, default=str)


def to_dataset(scene: Scene, out: RunOutput, attrs: dict) -> xr.Dataset:
    data_vars = {}
    for name, arr in out.frames.items():
        units, long_name = FRAME_VARIABLES.get(name, ("1", name))
        data_vars[name] = (("time", "particle"), np.asarray(arr), {"units": units, "long_name": long_name})
    data_vars["material"] = ("particle", scene.material.astype(np.int32),
                             {"units": "1", "long_name": "material index",
                              "materials": ", ".join(m.name for m in scene.materials)})
    data_vars["mass"] = ("particle", scene.mass, {"units": "kg m-1", "long_name": "particle mass per unit depth"})
    for name, arr in out.diagnostics.items():
        units, long_name = STEP_DIAGNOSTICS.get(name, ("1", name))
        data_vars[name] = ("step", np.asarray(arr), {"units": units, "long_name": long_name})
    coords = {
        "time": ("time", np.asarray(out.frame_times), {"units": "s", "long_name": "output time"}),
        "step_time": ("step", np.asarray(out.step_times), {"units": "s", "long_name": "time at the end of the step"}),
        "kind": ("particle", np.array([KIND_NAMES[int(k)] for k in scene.kind], dtype=str),
                 {"units": "1", "long_name": "particle kind: " + " or ".join(KIND_NAMES.values())}),
    }
    ds = xr.Dataset(data_vars, coords=coords)
    ds.attrs.update({k: _attr_value(v) for k, v in attrs.items()})
    ds.attrs.update({f"info_{k}": _attr_value(v) for k, v in out.info.items()})
    return ds


def kind_codes(ds: xr.Dataset) -> np.ndarray:
    """The solvers' kind code of every particle (FLUID 0, WALL 1) from a result's ``kind``
    coordinate; results written before it was a coordinate hold the codes themselves."""
    kind = np.asarray(ds["kind"].values)
    if kind.dtype.kind in "iu":
        return kind.astype(np.int8)
    names = kind.astype(str)
    out = np.full(names.shape, -1, dtype=np.int8)
    for c, name in KIND_NAMES.items():
        out[names == name] = c
    if (out < 0).any():
        raise ValueError(f"unknown particle kind {names[out < 0][0]!r} (known: {', '.join(KIND_NAMES.values())})")
    return out


def is_kind(ds: xr.Dataset, name: str) -> np.ndarray:
    """Which particles are of kind ``name`` ("fluid" or "wall"), for old and new results alike."""
    code = {n: c for c, n in KIND_NAMES.items()}
    if name not in code:
        raise ValueError(f"unknown particle kind {name!r} (known: {', '.join(code)})")
    return kind_codes(ds) == code[name]


def run_materials(ds: xr.Dataset) -> list[Material]:
    """The materials the run used, as stored in its result (the ``material`` variable indexes
    them): metrics and figures read these, never today's material library."""
    return [Material(**m) for m in json.loads(ds.attrs["materials"])]


def add_metrics(ds: xr.Dataset, metrics: dict[str, tuple[float, str, str]]) -> None:
    """Metrics as scalar variables: name -> (value, units, description)."""
    for name, (value, units, doc) in metrics.items():
        ds[name] = xr.DataArray(float(value), attrs={"units": units, "long_name": doc, "metric": 1})


def metric_names(ds: xr.Dataset) -> list[str]:
    return [k for k, v in ds.data_vars.items() if v.attrs.get("metric") == 1]


def output_mode() -> int:
    """The permissions of a new output file: 0666 less the process's umask."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def remove_stale_temporaries(path: Path) -> int:
    """Remove the temporary files an earlier, killed write of ``path`` left behind
    (``.NAME.*.tmp`` beside it); returns how many."""
    path = Path(path)
    n = 0
    for tmp in path.parent.glob(f".{glob_escape(path.name)}.*.tmp"):
        try:
            tmp.unlink()
            n += 1
        except OSError:
            pass
    return n


def glob_escape(name: str) -> str:
    return "".join(f"[{c}]" if c in "*?[]" else c for c in name)


def write_atomic(ds: xr.Dataset, path: Path) -> Path:
    """Write ``ds`` to ``path`` through a temporary file in the same folder and
    an atomic rename: a reader never sees a half-written file.  The file gets the
    permissions of any other output (0666 less the umask; the temporary file's own
    are 0600), and temporaries left by an earlier killed write are removed."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    os.chmod(tmp, output_mode())
    try:
        ds.to_netcdf(tmp, engine="netcdf4")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path
