"""Hydrostatic tank: the time-mean pressure against height, over p = rho0 g (H - y)."""
from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

from ..metrics.common import fluid
from ..plots import run_label, save
from ..dataset import run_materials


def pressure_profile(ds: xr.Dataset, run, path: Path) -> Path:
    """Time-mean pressure of every fluid particle against its mean height, over the metrics window."""
    block = run.geometry["fluid"][0]
    H = block["size"][1]
    rho0 = run_materials(ds)[0].density
    g = float(run.physics["gravity"])
    t0, t1 = run.case.metrics.get("window", [float(ds["time"][-1]) - 1, float(ds["time"][-1])])
    t = ds["time"].values
    w = fluid(ds.isel(time=np.flatnonzero((t >= t0) & (t <= t1))))
    y = w["y"].values.mean(axis=0) - block["origin"][1]
    p = w["p"].values.mean(axis=0)
    fig, ax = plt.subplots(figsize=(4, 4))
    ax.plot(p / (rho0 * g * H), y / H, ".", ms=2, alpha=0.5, label=f"{run_label(ds)}, time mean")
    yy = np.linspace(0, 1, 20)
    ax.plot(1 - yy, yy, "k-", label="rho0 g (H - y)")
    ax.set_xlabel("p / (rho0 g H)")
    ax.set_ylabel("y / H")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    return save(fig, path)


def figures(case, results: list[xr.Dataset], out_dir: Path) -> list[tuple[Path, str]]:
    run0 = case.runs()[0]
    out = []
    for ds in results:
        tag = ds.attrs["run_id"].split("[")[-1].rstrip("]").replace("=", "")
        path = Path(out_dir) / f"pressure_profile_{ds.attrs['backend']}_{tag}_{ds.attrs['run_key']}.png"
        out.append((pressure_profile(ds, run0, path),
                    f"{run_label(ds)}: time-mean pressure against height over the metrics window, "
                    "and the exact p = rho0 g (H - y)"))
    return out
