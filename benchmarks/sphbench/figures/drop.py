"""Drops under surface tension alone: the interior pressure against Young-Laplace,
and the mode-2 oscillation against Rayleigh/Lamb."""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

from ..plots import save as _save

from sphbench.reference_data import laplace_drop

from ..metrics import drop as drop_metrics
from ..metrics.common import fluid
from ..dataset import run_materials


def _label(ds, R0: float, d: float) -> str:
    """The line's resolution, backend and (isph-numba) the capillary force that acted."""
    force = ds.attrs.get("info_option_capillary_force")
    extra = f", {force}" if force else ""
    if ds.attrs.get("status", "ok") != "ok":
        extra += f", {ds.attrs['status']}"
    return f"R0/d = {R0 / d:.0f} ({ds.attrs['backend']}{extra})"


def drop_pressure(results: list[tuple[xr.Dataset, object]], path: Path) -> Path:
    """Interior pressure / (gamma/R0) against time, one line per resolution."""
    fig, ax = plt.subplots(figsize=(5.8, 3.8))
    for ds, run in sorted(results, key=lambda r: -float(r[0].attrs["spacing_m"])):
        f = fluid(ds)
        d = float(ds.attrs["spacing_m"])
        mat = run_materials(ds)[0]
        R0 = math.sqrt(f.sizes["particle"] * d * d / math.pi)
        dp = laplace_drop.pressure_jump(float(mat.surface_tension), R0)
        x, y, p = f["x"].values, f["y"].values, f["p"].values
        r = np.hypot(x - x.mean(axis=1, keepdims=True), y - y.mean(axis=1, keepdims=True))
        pin = np.array([p[k][r[k] < 0.5 * R0].mean() for k in range(p.shape[0])])
        ax.plot(ds["time"].values, pin / dp, label=_label(ds, R0, d))
    ax.axhline(1.0, color="k", lw=0.8, ls="--", label="Young-Laplace gamma/R0")
    ax.axhspan(0.95, 1.05, color="0.85", zorder=0, label="gate +-5 %")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("interior pressure / (gamma / R0)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("drop at rest: pressure jump", fontsize=10)
    return _save(fig, path)


def drop_oscillation(results: list[tuple[xr.Dataset, object]], path: Path) -> Path:
    """I_xx - I_yy against time with the reference period's cosine, one line per resolution."""
    fig, ax = plt.subplots(figsize=(6.2, 3.8))
    for ds, run in sorted(results, key=lambda r: -float(r[0].attrs["spacing_m"])):
        t, D = drop_metrics.deformation(ds)
        f = fluid(ds)
        d = float(ds.attrs["spacing_m"])
        R0 = math.sqrt(f.sizes["particle"] * d * d / math.pi)
        ax.plot(t, D / D[0], label=_label(ds, R0, d))
    if results:
        ds = results[0][0]
        mat = run_materials(ds)[0]
        f = fluid(ds)
        d = float(ds.attrs["spacing_m"])
        R0 = math.sqrt(f.sizes["particle"] * d * d / math.pi)
        T = laplace_drop.damped_period(float(mat.surface_tension), float(mat.density),
                                       float(mat.kinematic_viscosity), R0)
        tt = np.linspace(0, float(ds["time"].values[-1]), 400)
        ax.plot(tt, np.cos(2 * np.pi * tt / T), "k--", lw=0.8, label=f"Rayleigh/Lamb period {T * 1e3:.1f} ms")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("(I_xx - I_yy) / its initial value")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("elliptical drop: mode-2 oscillation", fontsize=10)
    return _save(fig, path)


def figures(case, results: list[xr.Dataset], out_dir: Path) -> list[tuple[Path, str]]:
    pairs = [(ds, None) for ds in results]
    if not pairs:
        return []
    if case.metrics.get("kind", "rest") == "rest":
        return [(drop_pressure(pairs, Path(out_dir) / f"{case.name}_pressure_jump.png"),
                 "interior pressure (within R0/2 of the centre) over gamma/R0 against time, every resolution; "
                 "the gate is +-5 %")]
    return [(drop_oscillation(pairs, Path(out_dir) / f"{case.name}_oscillation.png"),
             "I_xx - I_yy over its initial value against time, every resolution, with the Rayleigh/Lamb "
             "period's cosine")]
