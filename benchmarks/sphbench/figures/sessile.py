"""A half-drop on a wall under surface tension alone: its interior pressure against
Young-Laplace for the cap it keeps, and its contact angle against a neutral wall's."""
from __future__ import annotations

import json
from pathlib import Path

import matplotlib.pyplot as plt
import xarray as xr

from sphbench.reference_data import sessile_cap

from ..metrics import sessile as sessile_metrics
from ..metrics.common import fluid
from ..plots import save as _save
from ..dataset import run_materials


def _label(ds) -> str:
    d = float(ds.attrs["spacing_m"])
    R0 = float(json.loads(ds.attrs["resolved_parameters"])["parameters"]["R0"])
    parts = [ds.attrs["backend"]]
    force = ds.attrs.get("info_option_capillary_force")
    if force:
        parts.append(str(force))
    if force == "surface-energy" and "info_option_capillary_chain_ends" in ds.attrs:
        parts.append(f"{ds.attrs['info_option_capillary_chain_ends']} ends")
        if ds.attrs["info_option_capillary_chain_ends"] == "neutral" and "info_option_capillary_wall_normal" in ds.attrs:
            parts.append(f"{ds.attrs['info_option_capillary_wall_normal']} normal")
    return f"R0/d = {R0 / d:.0f} ({', '.join(parts)})"


def pressure_and_angle(results: list[xr.Dataset], path: Path) -> Path:
    """Two panels against time: p_interior R / gamma and the contact angle, one line per run."""
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(10.0, 5.2))
    colours = plt.get_cmap("tab10")
    for n, ds in enumerate(sorted(results, key=lambda r: (-float(r.attrs["spacing_m"]), _label(r)))):
        gamma = float(run_materials(ds)[0].surface_tension)
        ratio, angle = sessile_metrics.frame_series(fluid(ds), float(ds.attrs["spacing_m"]), gamma)
        t = ds["time"].values
        style = "-" if float(ds.attrs["spacing_m"]) == min(float(r.attrs["spacing_m"]) for r in results) else ":"
        ax0.plot(t[1:], ratio[1:], style, lw=1.2, color=colours(n % 10), label=_label(ds))
        ax1.plot(t, angle, style, lw=1.2, color=colours(n % 10))
    ax0.axhline(1.0, color="k", lw=0.8, ls="--", label="Young-Laplace gamma/R")
    ax0.axhspan(0.95, 1.05, color="0.85", zorder=0, label="gate +-5 %")
    ax0.set_ylim(0.4, 1.6)
    ax1.axhline(sessile_cap.neutral_contact_angle_deg(), color="k", lw=0.8, ls="--", label="neutral wall: 90 deg")
    ax1.axhspan(80, 100, color="0.85", zorder=0, label="gate +-10 deg")
    for ax, lab in ((ax0, "interior pressure / (gamma / R of the cap)"), (ax1, "contact angle [deg]")):
        ax.set_xlabel("t [s]")
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    ax1.legend(fontsize=7, loc="lower left")
    handles, labels = ax0.get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=7, frameon=False)
    fig.suptitle("half-drop on a wall, no gravity (finest resolution solid, coarser dotted)", fontsize=10)
    fig.subplots_adjust(bottom=0.3, wspace=0.25)
    return _save(fig, path)


def figures(case, results: list[xr.Dataset], out_dir: Path) -> list[tuple[Path, str]]:
    if not results:
        return []
    return [(pressure_and_angle(results, Path(out_dir) / f"{case.name}_pressure_and_angle.png"),
             "interior pressure over gamma/R of the cap (R from the drop's height and base, frame by frame) "
             "and the contact angle against time, every run, each labelled with the capillary force and the "
             "treatment of the polygon's ends; the wall is neutral (Young's angle 90 degrees)")]
