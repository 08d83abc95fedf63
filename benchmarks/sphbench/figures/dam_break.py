"""Dam break: the surge front Z(T) over Martin & Moyce (1952), the Ritter front and the
Navier-Stokes (interFoam) front on its finest mesh (stored data: reference_data/interfoam_dam_break.py)."""
from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

from ..plots import run_label, save


def front(datasets: list[xr.Dataset], path: Path) -> Path:
    """Z(T) of each run over Martin & Moyce (n^2 = 2), the Ritter front Z = 1 + 2T and the
    stored interFoam front of the finest mesh (a black solid line)."""
    from sphbench.reference_data import interfoam_dam_break as ns
    from sphbench.reference_data import martin_moyce

    fig, ax = plt.subplots(figsize=(5.5, 4))
    exp = martin_moyce.load_front("figure3")
    st = martin_moyce.load_front("stations")
    for ds in datasets:
        ax.plot(ds["front_T"], ds["front_Z"], "-", lw=1.2, label=run_label(ds))
    _, nsf = ns.load_front(ns.FINEST)
    ax.plot(nsf["T"], nsf["Z"], "k-", lw=1.4, label=f"Navier-Stokes (interFoam, mesh a/{ns.MESHES[ns.FINEST]})")
    ax.plot(exp["T"], exp["Z"], "ks", ms=4, label="Martin & Moyce 1952 (Fig. 3)")
    ax.plot(st["T"], st["Z"], "k^", ms=4, mfc="none", label="Martin & Moyce 1952 (stations)")
    T = np.linspace(0, float(exp["T"].max()), 50)
    ax.plot(T, martin_moyce.ritter_front(T), "k:", lw=1, label="Ritter Z = 1 + 2T (upper bound)")
    ax.set_xlabel("T = n t sqrt(g/a)")
    ax.set_ylabel("Z = x/a")
    ax.set_ylim(0.8, None)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return save(fig, path)


def figures(case, results: list[xr.Dataset], out_dir: Path) -> list[tuple[Path, str]]:
    with_front = [ds for ds in results if "front_Z" in ds]
    if not with_front:
        return []
    from sphbench.reference_data import interfoam_dam_break as ns

    return [(front(with_front, Path(out_dir) / "front.png"),
             "surge front Z = x/a against T = n t sqrt(g/a): every run over Martin & Moyce (1952, n^2 = 2) "
             "and the shallow-water (Ritter) front; the black line is OpenFOAM's interFoam (VOF, air above, no-slip) "
             f"on square cells of a/{ns.MESHES[ns.FINEST]} (reference_data/interfoam_dam_break.py)")]
