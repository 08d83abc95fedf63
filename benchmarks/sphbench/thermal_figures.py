"""Figures and summary lines of the thermal cases (``stefan``, ``freezing_slope``),
made from result datasets only; called by ``sphbench report``.

* stefan: the front and final profile of the runs with the case's own settings
  (no ``--set`` overrides), one per resolution, and the observed order of
  convergence of the front error over them;
* freezing_slope: liquid/frozen/wall snapshots (the seed's Fig. 8), an animation,
  the frozen fraction and the frozen-layer thickness along the plate, and L(t)
  beside the isothermal slope run's at the same angle (when one is on disk).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import xarray as xr

from . import plots


def _case_defaults(ds: xr.Dataset) -> bool:
    return json.loads(ds.attrs.get("case_overrides", "[]")) == [] and not json.loads(
        ds.attrs.get("backend_options", "{}") or "{}")


def stefan_lines(results: list[xr.Dataset]) -> list[str]:
    """Front error per spacing and the observed order (least squares over the runs)."""
    from .metrics.stefan import observed_order
    runs = sorted((ds for ds in results if _case_defaults(ds)), key=lambda d: -float(d.attrs["spacing_m"]))
    if len(runs) < 2:
        return []
    d = [float(ds.attrs["spacing_m"]) for ds in runs]
    e = [float(ds["front_error_final"]) for ds in runs]
    cells = ", ".join(f"d = {1e3 * a:.4g} mm: {100 * b:.3g} %" for a, b in zip(d, e))
    return [f"- front error at the final time ({cells}); observed order {observed_order(d, e):.2f}"]


def case_figures(reference: str, results: list[xr.Dataset], out: Path, runs_dir: Path | None = None
                 ) -> tuple[list[Path], list[str]]:
    figs: list[Path] = []
    lines: list[str] = []
    if reference == "stefan":
        runs = [ds for ds in results if _case_defaults(ds)] or results
        figs.append(plots.stefan_front_and_profile(runs, out / "front_and_profile.png",
                                                   "Stefan problem: SPH against the two-phase Neumann solution"))
        lines += stefan_lines(results)
    elif reference == "freezing_slope":
        ds = max(results, key=lambda d: d.attrs.get("created_utc", ""))
        end = float(ds["time"].values[-1])
        times = list(np.linspace(0.0, end, 6))
        figs.append(plots.freezing_snapshots(ds, times, out / "snapshots.png"))
        gif = plots.freezing_animation(ds, out / "freezing.gif")
        lines.append(f"- animation: [{gif.name}]({gif.name})")
        figs.append(plots.freezing_history(ds, out / "frozen_fraction_and_layer.png", times[1:],
                                           title="frozen mass fraction; frozen layer along the plate"))
        iso = _isothermal_partner(ds, runs_dir)
        resolved = json.loads(ds.attrs["resolved_parameters"])
        exit_x = float(resolved["parameters"].get("B", 0.0))
        figs.append(plots.freezing_front_against_isothermal(ds, iso, exit_x, out / "front_L.png",
                                                            "L(t): freezing against isothermal"))
        if iso is None:
            lines.append("- no isothermal slope run at this angle and spacing on disk: "
                         "`sphbench run slope --sweep theta_deg=19.5 --sweep paper_dt=0`")
    return figs, lines


def _isothermal_partner(ds: xr.Dataset, runs_dir: Path | None) -> xr.Dataset | None:
    """The newest finished isothermal ``slope`` run at the same angle and spacing."""
    from .report import latest_results
    from .runner import RUNS_DIR
    theta = json.loads(ds.attrs["resolved_parameters"])["physics"].get("gravity_angle_deg", 0.0)
    best = None
    for other in latest_results("slope", runs_dir or RUNS_DIR):
        phys = json.loads(other.attrs["resolved_parameters"])["physics"]
        if (other.attrs["status"] == "ok" and abs(phys.get("gravity_angle_deg", 0.0) - theta) < 1e-9
                and abs(float(other.attrs["spacing_m"]) - float(ds.attrs["spacing_m"])) < 1e-12
                and int(json.loads(other.attrs["sweep_point"]).get("paper_dt", 0)) == 0):
            if best is None or other.attrs["created_utc"] > best.attrs["created_utc"]:
                best = other
    return best
