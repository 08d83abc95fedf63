"""Dam break against a wall: the pressure at the far wall's sensors over Buchner (2002)."""
from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

from ..plots import run_label, save
from ..dataset import run_materials


def probes(datasets: list[xr.Dataset], path: Path, H: float, g: float) -> Path:
    """p/(rho g H) at P1 and P2 against t sqrt(g/H): every run over the experiment."""
    from sphbench.reference_data import buchner_impact

    fig, axes = plt.subplots(2, 1, figsize=(7.5, 6), sharex=True)
    for ax, sensor in zip(axes, ("P1", "P2")):
        exp = buchner_impact.load_sensor(sensor)
        for ds in datasets:
            var = f"probe_{sensor.lower()}_p"
            if var not in ds:
                continue
            rho = float(run_materials(ds)[0].density)
            ax.plot(ds["time"].values * np.sqrt(g / H), ds[var].values / (rho * g * H), lw=0.9, label=run_label(ds))
        ax.plot(exp["t_star"], exp["p_star"], "k.", ms=4, label=f"Buchner 2002, {sensor} (y = {exp.attrs['probe_y_m']} m)")
        ax.set_ylabel("p / (rho g H)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, loc="upper left")
    axes[-1].set_xlabel("t sqrt(g/H)")
    axes[-1].set_xlim(1.5, None)
    return save(fig, path)


def figures(case, results: list[xr.Dataset], out_dir: Path) -> list[tuple[Path, str]]:
    with_probe = [ds for ds in results if "probe_p1_p" in ds]
    if not with_probe:
        return []
    H = float(case.runs()[0].geometry["fluid"][0]["size"][1])
    g = float(case.runs()[0].physics["gravity"])
    return [(probes(with_probe, Path(out_dir) / "wall_pressure.png", H, g),
             "pressure on the far wall at sensors P1 (0.16 m) and P2 (0.58 m) against t sqrt(g/H): every run over "
             "Buchner (2002)'s measurement (digitised); frames are instants, so peaks shorter than the output "
             "interval are missed")]
