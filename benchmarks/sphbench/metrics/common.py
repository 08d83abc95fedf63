"""Metrics every case can use, computed from a result dataset alone."""
from __future__ import annotations

import json

import numpy as np
import xarray as xr

from ..dataset import is_kind


def fluid(ds: xr.Dataset) -> xr.Dataset:
    return ds.isel(particle=np.flatnonzero(is_kind(ds, "fluid")))


def wall_crossings(ds: xr.Dataset) -> int:
    """Fluid particles that are, in any output frame, on the wrong side of a wall
    face (negative signed distance while their projection lies on the face).

    The faces come from the dataset's ``walls`` attribute (start, end, inward normal).
    "Behind" counts only up to the wall's thickness (its layers of particles), as the
    backend's safety net does: the far face of a solid wall block has the fluid
    beyond the block behind it, not inside it.
    """
    walls = json.loads(ds.attrs.get("walls", "[]"))
    f = fluid(ds)
    x = f["x"].values
    y = f["y"].values
    depth = _wall_thickness(ds)
    crossed = np.zeros(x.shape[1], bool)
    for w in walls:
        (x0, y0), (x1, y1), (nx, ny) = w["start"], w["end"], w["normal"]
        tx, ty = x1 - x0, y1 - y0
        length2 = tx * tx + ty * ty
        s = ((x - x0) * tx + (y - y0) * ty) / length2
        dist = (x - x0) * nx + (y - y0) * ny
        crossed |= np.any((dist < 0) & (dist > -depth) & (s > 0) & (s < 1), axis=0)
    return int(crossed.sum())


def _wall_thickness(ds: xr.Dataset) -> float:
    """Thickness [m] of the walls: the layers the scene builder laid (the result's
    ``wall_layers``) times the spacing.  Results written before it was recorded re-derive it
    from the case ("auto" = ceil(support radius / d), as the builder does)."""
    import math
    d = float(ds.attrs["spacing_m"])
    if ds.attrs.get("wall_layers") not in (None, "", "None", "null"):
        return int(ds.attrs["wall_layers"]) * d
    resolved = json.loads(ds.attrs.get("resolved_parameters", "{}"))
    layers = resolved.get("geometry", {}).get("wall_layers", "auto")
    if layers != "auto":
        return int(layers) * d
    num = resolved.get("numerics", {})
    h = float(num.get("h_factor", 2.0)) * d
    support = 2.0 * (h if num.get("kernel_support", "2h") == "2h" else 0.5 * h)
    return math.ceil(support / d - 1e-9) * d


def window(ds: xr.Dataset, t0: float, t1: float) -> xr.Dataset:
    t = ds["time"].values
    return ds.isel(time=np.flatnonzero((t >= t0 - 1e-12) & (t <= t1 + 1e-12)))


def speeds(ds: xr.Dataset) -> np.ndarray:
    """|u| of fluid particles, (time, particle)."""
    f = fluid(ds)
    return np.hypot(f["u"].values, f["v"].values)


#: the names :func:`common_metrics` adds to every case's metrics
NAMES = frozenset({"wall_guard_moves", "wall_contact_per_step", "wall_contact_momentum"})


def common_metrics(ds: xr.Dataset) -> dict[str, tuple[float, str, str]]:
    """Metrics of every case: how often a backend's wall safety net acted (NaN if the
    backend reports no such diagnostic; with a net on, ``wall_crossings`` is 0 by
    construction, and this count says how much work the net did), and what the walls'
    contact condition (``solvers/common/wall_contact.py``) did: the fluid particles it
    acted on per step and the momentum it gave the fluid over the run (NaN where the
    backend has no such diagnostic)."""
    moves = float(ds["wall_guard_moves"].sum()) if "wall_guard_moves" in ds else float("nan")
    out = {"wall_guard_moves": (moves, "1", "particle moves by the wall safety net over the run")}
    if "wall_contact_impulse_x" in ds:            # a projection (isph-numba): momentum per step
        count = ds["wall_contact_moves"].values
        jx, jy = float(ds["wall_contact_impulse_x"].sum()), float(ds["wall_contact_impulse_y"].sum())
    elif "wall_contact_force_x" in ds:            # a contact pressure (wcsph-numba): force x dt
        count = ds["wall_contact_pushes"].values
        dt = ds["dt"].values
        jx = float(np.sum(ds["wall_contact_force_x"].values * dt))
        jy = float(np.sum(ds["wall_contact_force_y"].values * dt))
    else:
        count, jx, jy = None, float("nan"), float("nan")
    out["wall_contact_per_step"] = (float(np.mean(count)) if count is not None and len(count) else float("nan"), "1",
                                    "fluid particles the wall contact acted on, mean per step")
    out["wall_contact_momentum"] = (float(np.hypot(jx, jy)), "kg s-1",
                                    "momentum per metre of depth the wall contact gave the fluid over the run")
    return out
