"""Stefan problem: the front s(t) of each run against the two-phase Neumann solution,
the temperature profile at the final time, and the observed order of convergence
of the final front error over the runs made with the case's own settings."""
from __future__ import annotations

import json
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

from ..metrics import stefan
from ..metrics.common import fluid
from ..plots import save as _save


def _case_defaults(ds: xr.Dataset) -> bool:
    """Made with the case's own settings (no --set override, no backend option)."""
    return json.loads(ds.attrs.get("case_overrides", "[]") or "[]") == [] and not json.loads(
        ds.attrs.get("backend_options", "{}") or "{}")


def stefan_front_and_profile(datasets: list[xr.Dataset], path: Path, title: str = "") -> Path:
    """Stefan case: front s(t) of each run against the Neumann solution (left) and the
    temperature profile at the final time (right, particles against the exact profile).

    ``datasets``: results of the ``stefan`` case (e.g. one per resolution), each labelled
    by its spacing; the reference is rebuilt from each dataset's own provenance.
    """
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
    ref = None
    for ds in sorted(datasets, key=lambda d: -float(d.attrs["spacing_m"])):
        run = stefan.run_of(ds)
        ref = stefan.reference(run, ds)
        t, s = stefan.front_positions(ds, run)
        label = f"d = {1e3 * float(ds.attrs['spacing_m']):.3g} mm"
        ax1.plot(t, 1e3 * s, "o-", ms=3, label=label)
        f = fluid(ds)
        x0 = float(run.geometry["fluid"][0]["origin"][0])
        x = f["x"].values[-1] - x0
        ax2.plot(1e3 * x, f["temperature"].values[-1] - 273.15, ".", ms=2, label=label)
    if ref is not None:
        tt = np.linspace(0.0, float(datasets[0]["time"].values[-1]), 200)
        ax1.plot(tt, 1e3 * ref.front_position(tt), "k-", lw=1, label=f"Neumann (lambda = {ref.lam:.4f})")
        xx = np.linspace(0.0, 1e3 * max(float(stefan.run_of(d).geometry["fluid"][0]["size"][0]) for d in datasets), 400)
        t_end = float(datasets[0]["time"].values[-1])
        ax2.plot(xx, ref.temperature(xx * 1e-3, t_end) - 273.15, "k-", lw=1, label="Neumann")
        ax2.axvline(1e3 * float(ref.front_position(t_end)), color="0.6", lw=0.8, ls="--")
        ax2.set_xlim(0, 4 * 1e3 * float(ref.front_position(t_end)))
        ax2.set_title(f"t = {t_end:g} s", fontsize=9)
    ax1.set_xlabel("t [s]")
    ax1.set_ylabel("front s [mm]")
    ax1.legend(fontsize=7)
    ax2.set_xlabel("x [mm]")
    ax2.set_ylabel("T [C]")
    ax2.legend(fontsize=7, markerscale=4)
    if title:
        fig.suptitle(title, fontsize=10)
    return _save(fig, path)


def figures(case, results: list[xr.Dataset], out_dir: Path) -> list[tuple[Path, str]]:
    runs = [ds for ds in results if _case_defaults(ds)] or results
    path = stefan_front_and_profile(runs, Path(out_dir) / "stefan_front_and_profile.png",
                                    "Stefan problem: SPH against the two-phase Neumann solution")
    caption = ("front s(t) (frozen volume per unit height) of each resolution against Neumann's "
               "s = 2 lambda sqrt(alpha_s t) (left) and the temperature at the final time against the exact "
               "profile (right; dashed: the exact front)")
    if len(runs) >= 2:
        d = [float(ds.attrs["spacing_m"]) for ds in runs]
        e = [float(ds["front_error_final"]) for ds in runs]
        cells = ", ".join(f"d = {1e3 * a:.4g} mm: {100 * b:.3g} %" for a, b in zip(d, e))
        caption += f"; final front error {cells}, observed order {stefan.observed_order(d, e):.2f}"
    return [(path, caption)]
