"""Slope (the seed's Figs. 5-7): L(t) at every angle against Huppert (1982) and the
lubrication model solved from the release (``reference_data.thin_film_slope``'s stored
fronts), the particles at chosen times (y stretched), an animation, and the seed's ordering
check (L larger at larger theta at every time after 0.2 s)."""
from __future__ import annotations

import json
import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

from ..plots import save as _save
from matplotlib.animation import FuncAnimation, PillowWriter

from sphbench.reference_data import huppert_slope as huppert

from ..dataset import kind_codes
from ..metrics import slope as slope_metrics
from ..metrics.common import fluid

KIND_COLOURS = {0: "tab:blue", 1: "0.55"}


def _theta_deg(ds) -> float:
    return float(json.loads(ds.attrs["resolved_parameters"])["physics"].get("gravity_angle_deg", 0.0))


def _method(ds) -> list[str]:
    """The backend and, where it says, the capillary force that acted."""
    force = ds.attrs.get("info_option_capillary_force")
    return [ds.attrs["backend"]] + ([force] if force else [])


def wall_treatment(ds) -> str:
    """What held the fluid off the walls in a run: the wall contact and/or the safety net
    (their distances in spacings, from the options the backend recorded)."""
    contact = float(ds.attrs.get("info_option_wall_contact", 0.0) or 0.0)
    net = float(ds.attrs.get("info_option_wall_clearance", 0.0) or 0.0)
    parts = ([f"wall contact {contact:g} d"] if contact else []) + ([f"safety net {net:g} d"] if net else [])
    return " + ".join(parts) or "kernel wall alone"


def _made_as_the_case_says(ds) -> bool:
    return ds.attrs.get("case_overrides", "") in ("", "[]")


def fronts_by_wall_treatment(results: list[tuple[xr.Dataset, object]], path: Path, title: str = "") -> Path:
    """L(t) of runs that differ in how the walls hold the fluid (one colour per treatment,
    solid at d = 0.5 mm, dash-dot finer), with the count of particles that crossed the plate."""
    fig, ax = plt.subplots(figsize=(6.2, 4.2))
    treatments = sorted({wall_treatment(ds) for ds, _ in results})
    colours = plt.get_cmap("tab10")
    for ds, run in sorted(results, key=lambda r: (wall_treatment(r[0]), -float(r[0].attrs["spacing_m"]))):
        s = slope_metrics.setup(ds, run)
        t, xf = slope_metrics.front_series(ds)
        d_mm = s["d"] * 1e3
        crossed = float(ds["wall_crossings"]) if "wall_crossings" in ds else float("nan")
        others = [o.split(".")[-1] for o in json.loads(ds.attrs.get("case_overrides", "[]") or "[]")
                  if "wall_" not in o and "resolution" not in o]       # what else the run changed
        ax.plot(t, (xf - s["exit_x"]) * 1e3, "-" if abs(d_mm - 0.5) < 1e-6 else "-.",
                color=colours(treatments.index(wall_treatment(ds))), lw=1.5,
                label=f"{wall_treatment(ds)}, d = {d_mm:g} mm{' (' + ', '.join(others) + ')' if others else ''}: "
                      f"{crossed:.0f} crossed")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("L = front - tank exit [mm]")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title(title or "slope: L(t) by wall treatment", fontsize=10)
    return _save(fig, path)


def front_against_huppert(results: list[tuple[xr.Dataset, object]], path: Path, title: str = "") -> Path:
    """L(t) = x_f - x_exit of each (dataset, run), one colour per angle, with
    Huppert's x_N - x_exit dashed and the lubrication model solved from the release dotted
    (drawn where Huppert's Re < 1 would hold is not marked: the report's table gives the
    validity numbers)."""
    fig, ax = plt.subplots(figsize=(6.2, 4.2))
    cmap = plt.get_cmap("plasma")
    results = sorted(results, key=lambda r: (_theta_deg(r[0]), -float(r[0].attrs["spacing_m"])))
    thetas = sorted({_theta_deg(ds) for ds, _ in results})
    drawn_ns = set()
    for ds, run in results:
        s = slope_metrics.setup(ds, run)
        t, xf = slope_metrics.front_series(ds)
        th = _theta_deg(ds)
        c = cmap(0.1 + 0.75 * thetas.index(th) / max(len(thetas) - 1, 1))
        d_mm = s["d"] * 1e3
        style = "-" if abs(d_mm - 0.5) < 1e-6 else (":" if d_mm > 0.5 else "-.")   # coarser dotted, finer dash-dot
        ax.plot(t, (xf - s["exit_x"]) * 1e3, style, color=c, lw=1.6,
                label=f"SPH {th:g} deg, d = {d_mm:g} mm ({', '.join(_method(ds))})")
        tt = np.linspace(max(t[1], 1e-3), t[-1], 200)
        xn = huppert.front_position(tt, s["area"], s["nu"], s["theta"], s["g"])
        if style == "-":
            ax.plot(tt, (xn - s["exit_x"]) * 1e3, "--", color=c, lw=1.0, label=f"Huppert (1982) {th:g} deg")
            lub = slope_metrics.lubrication_front(s, run.geometry["fluid"][0])
            if lub is not None:
                ax.plot(lub[0], lub[1] * 1e3, ":", color=c, lw=1.2, label=f"lubrication from the release {th:g} deg")
        ns = slope_metrics.ns_front(s, run.geometry["fluid"][0]) if "heat_conduction" not in run.physics["modules"] else None
        if ns is not None and th not in drawn_ns:
            drawn_ns.add(th)
            ax.plot(ns[0], ns[1] * 1e3, "-", color="k", lw=0.9, alpha=0.8,
                    label=f"Navier-Stokes (interFoam, {slope_metrics.NS_LABEL}) {th:g} deg")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("L = front - tank exit [mm]")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=1 if len(thetas) == 1 else 2, loc="upper left")
    ax.set_title(title or "slope: front L(t) against Huppert's similarity solution", fontsize=10)
    return _save(fig, path)


def film_profile(ds: xr.Dataset, t: float, bin_spacings: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """(x, h): the SPH film's thickness along the plate at the frame nearest ``t``, the fluid
    particles' area (N d^2) per bin of ``bin_spacings`` spacings, over the bin's length."""
    f = fluid(ds)
    d = float(ds.attrs["spacing_m"])
    k = int(np.argmin(np.abs(ds["time"].values - t)))
    x = f["x"].values[k]
    w = bin_spacings * d
    edges = np.arange(0.0, float(np.nanmax(x)) + 2 * w, w)
    count, _ = np.histogram(x, bins=edges)
    return 0.5 * (edges[1:] + edges[:-1]), count * d * d / w


def film_against_ns(results: list[tuple[xr.Dataset, object]], path: Path, t: float = 2.5) -> Path | None:
    """h(x) at ``t`` of every run that has a Navier-Stokes reference, over the reference's."""
    from sphbench.reference_data import interfoam_slope as ns

    # the stored profile is the reference run's at ns.THETA_DEG
    sel = [(ds, run) for ds, run in results if abs(_theta_deg(ds) - ns.THETA_DEG) < 1e-9
           and slope_metrics.ns_front(slope_metrics.setup(ds, run), run.geometry["fluid"][0]) is not None
           and "heat_conduction" not in run.physics["modules"]]
    if not sel:
        return None
    fig, ax = plt.subplots(figsize=(6.8, 3.6))
    _, prof = ns.load_profiles(slope_metrics.NS_MESH)
    column = f"h_{t:g}"
    ax.plot(prof["x"] * 1e3, prof[column] * 1e3, "k-", lw=1.2, label=f"Navier-Stokes (interFoam, {slope_metrics.NS_LABEL})")
    for ds, _ in sorted(sel, key=lambda p: -float(p[0].attrs["spacing_m"])):
        x, h = film_profile(ds, t)
        ax.plot(x * 1e3, h * 1e3, lw=1.0, label=f"SPH d = {float(ds.attrs['spacing_m']) * 1e3:g} mm ({', '.join(_method(ds))})")
    ax.set_xlabel("x along the plate from the back wall [mm]")
    ax.set_ylabel("film thickness h [mm]")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(f"slope 19.5 deg: film profile at t = {t:g} s", fontsize=10)
    return _save(fig, path)


def slope_snapshots(ds: xr.Dataset, times: list[float], path: Path, title: str = "") -> Path:
    """The particles at the frames nearest ``times``, one row each, plate frame, y stretched."""
    n = len(times)
    fig, axes = plt.subplots(n, 1, figsize=(9, 0.95 * n + 0.6), sharex=True, squeeze=False)
    kind = kind_codes(ds)
    f = fluid(ds)
    xmax = float(np.nanmax(f["x"].values)) * 1.08
    ymax = float(np.nanmax(f["y"].values)) * 1.25
    d = float(ds.attrs["spacing_m"])
    for ax, t in zip(axes[:, 0], times):
        k = int(np.argmin(np.abs(ds["time"].values - t)))
        x, y = ds["x"].values[k], ds["y"].values[k]
        w = (kind == 1) & (y > -3 * d) & (x < xmax)
        ax.scatter(x[w] * 1e3, y[w] * 1e3, s=0.6, c=KIND_COLOURS[1], lw=0)
        ax.scatter(x[kind == 0] * 1e3, y[kind == 0] * 1e3, s=0.8, c=KIND_COLOURS[0], lw=0)
        ax.set_xlim(-2, xmax * 1e3)
        ax.set_ylim(-3 * d * 1e3, ymax * 1e3)
        ax.text(0.995, 0.85, f"t = {ds['time'].values[k]:.2f} s", transform=ax.transAxes, ha="right", fontsize=8)
        ax.set_ylabel("y [mm]", fontsize=8)
        ax.tick_params(labelsize=7)
    axes[-1, 0].set_xlabel("x along the plate [mm] (y stretched)")
    fig.suptitle(title or f"{ds.attrs['run_id']} on {ds.attrs['backend']}", fontsize=10)
    return _save(fig, path)


def slope_animation(ds: xr.Dataset, path: Path, fps: int = 10) -> Path:
    """A GIF of the particles of one run, every frame."""
    kind = kind_codes(ds)
    f = fluid(ds)
    xmax = float(np.nanmax(f["x"].values)) * 1.08
    ymax = float(np.nanmax(f["y"].values)) * 1.25
    d = float(ds.attrs["spacing_m"])
    fig, ax = plt.subplots(figsize=(9, 1.6))
    x0, y0 = ds["x"].values[0], ds["y"].values[0]
    w = (kind == 1) & (y0 > -3 * d) & (x0 < xmax)
    ax.scatter(x0[w] * 1e3, y0[w] * 1e3, s=0.6, c=KIND_COLOURS[1], lw=0)
    sc = ax.scatter(x0[kind == 0] * 1e3, y0[kind == 0] * 1e3, s=0.8, c=KIND_COLOURS[0], lw=0)
    label = ax.text(0.995, 0.8, "", transform=ax.transAxes, ha="right", fontsize=8)
    ax.set_xlim(-2, xmax * 1e3)
    ax.set_ylim(-3 * d * 1e3, ymax * 1e3)
    ax.set_xlabel("x along the plate [mm] (y stretched)", fontsize=8)
    ax.set_title(f"{ds.attrs['run_id']} on {ds.attrs['backend']}", fontsize=9)

    def update(k):
        sc.set_offsets(np.column_stack([ds["x"].values[k][kind == 0], ds["y"].values[k][kind == 0]]) * 1e3)
        label.set_text(f"t = {ds['time'].values[k]:.2f} s")
        return sc, label

    anim = FuncAnimation(fig, update, frames=ds.sizes["time"], blit=False)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.gif")
    anim.save(tmp, writer=PillowWriter(fps=fps), dpi=90)
    plt.close(fig)
    tmp.replace(path)
    return path


def slope_ordering(results: list[tuple[xr.Dataset, object]], after: float = 0.2) -> dict:
    """The seed's qualitative finding: L larger at larger theta at every output time
    after ``after`` [s].  Over the runs at one spacing and dt rule; returns
    {"holds": bool, "violations": [(t, theta_low, theta_high), ...], "angles": [...]}."""
    series = {}
    for ds, run in results:
        t, xf = slope_metrics.front_series(ds)
        series[_theta_deg(ds)] = (t, xf)
    angles = sorted(series)
    violations = []
    for lo, hi in zip(angles[:-1], angles[1:]):
        t_lo, x_lo = series[lo]
        t_hi, x_hi = series[hi]
        n = min(len(t_lo), len(t_hi))
        for k in range(n):
            if t_lo[k] > after + 1e-12 and not x_hi[k] > x_lo[k]:
                violations.append((float(t_lo[k]), lo, hi))
    return {"holds": not violations and len(angles) > 1, "violations": violations, "angles": angles}


def _pairs(case, results):
    return [(ds, case.runs(json.loads(ds.attrs.get("sweep_point", "{}")))[0]) for ds in results]


def figures(case, results: list[xr.Dataset], out_dir: Path) -> list[tuple[Path, str]]:
    out = Path(out_dir)
    every = _pairs(case, results)
    pairs = [(ds, r) for ds, r in every if _made_as_the_case_says(ds)]     # experiments (--set) apart
    figs: list[tuple[Path, str]] = []

    def rule(ds):
        return int(json.loads(ds.attrs.get("sweep_point", "{}")).get("paper_dt", 0))

    seed = [(ds, r) for ds, r in pairs if abs(float(ds.attrs["spacing_m"]) - 5e-4) < 1e-9]
    for value, label in ((0, "guard dt"), (1, "paper dt")):
        sel = [(ds, r) for ds, r in seed if rule(ds) == value]
        if not sel:
            continue
        order = slope_ordering(sel)
        verdict = ("holds" if order["holds"] else
                   (f"does not hold ({len(order['violations'])} violations, first at t = {order['violations'][0][0]:g} s "
                    f"between {order['violations'][0][1]:g} and {order['violations'][0][2]:g} deg)"
                    if order["violations"] else "needs two angles"))
        path = front_against_huppert(sel, out / f"slope_front_L_{label.replace(' ', '_')}.png",
                                     f"slope, d = 0.5 mm, {label}: L(t) against Huppert (1982)")
        broken = "; ".join(f"{_theta_deg(ds):g} deg: dt = {float(json.loads(ds.attrs['resolved_parameters'])['numerics']['dt']):.3g} s "
                           f"breaks {ds.attrs.get('info_dt_criteria_broken', '?')} (max CFL number "
                           f"{float(ds.attrs.get('info_max_cfl_number', float('nan'))):.2f}, "
                           f"{float(ds.attrs.get('info_mean_correction_iterations', float('nan'))):.1f} correction passes/step)"
                           for ds, _ in sorted(sel, key=lambda p: _theta_deg(p[0])))
        figs.append((path, f"front L(t) = x_f - tank exit at every angle ({label}), Huppert's x_N dashed; the seed's "
                           f"ordering (L larger at larger theta at every time after 0.2 s) {verdict}. The paper's "
                           f"Fig. 7 points are not available. Time-step guard: {broken}."))
    mid = [(ds, r) for ds, r in seed if abs(_theta_deg(ds) - 19.5) < 1e-9 and rule(ds) == 0]
    if mid:
        ds = mid[0][0]
        figs.append((slope_snapshots(ds, [0.0, 0.5, 1.0, 1.5, 2.0, 2.5], out / "slope_snapshots_19.5deg.png",
                                     "slope 19.5 deg, d = 0.5 mm: oil (blue) and plate (grey)"),
                     "particles at t = 0, 0.5, ..., 2.5 s at 19.5 deg (the counterpart of the seed's Fig. 5); "
                     f"animation: slope_19.5deg.gif"))
        slope_animation(ds, out / "slope_19.5deg.gif")
    # the resolution study: every run at 19.5 deg (a finer spacing is an override) with the
    # default's wall treatment (runs that change it have a figure of their own, below)
    default_walls = {wall_treatment(ds) for ds, _ in mid} or {wall_treatment(ds) for ds, _ in every}
    res = [(ds, r) for ds, r in every if abs(_theta_deg(ds) - 19.5) < 1e-9 and rule(ds) == 0
           and wall_treatment(ds) in default_walls]
    if len({float(ds.attrs["spacing_m"]) for ds, _ in res}) > 1:
        figs.append((front_against_huppert(res, out / "slope_front_L_resolution.png",
                                           "slope 19.5 deg: L(t) at every spacing"),
                     "front L(t) at 19.5 deg at every spacing run (solid: the seed's 0.5 mm; dotted: coarser; dash-dot: "
                     "finer), with the Navier-Stokes reference (black: interFoam, mesh a3 at dt/4), Huppert (dashed) and "
                     "the lubrication model (dotted)"))
    profile = film_against_ns(res, out / "slope_film_profile_19.5deg.png")
    if profile is not None:
        figs.append((profile, "film thickness h(x) at t = 2.5 s at 19.5 deg: each SPH spacing (particle area per "
                              "2-spacing bin) over the Navier-Stokes reference's (interFoam: the oil volume fraction "
                              "summed across the plate)"))
    walls = [(ds, r) for ds, r in every if abs(_theta_deg(ds) - 19.5) < 1e-9 and rule(ds) == 0]
    if len({wall_treatment(ds) for ds, _ in walls}) > 1:
        figs.append((fronts_by_wall_treatment(walls, out / "slope_front_L_walls.png",
                                              "slope 19.5 deg: L(t) by how the walls hold the fluid"),
                     "front L(t) at 19.5 deg of runs that differ in the wall treatment (the default's wall contact, "
                     "the old safety net, neither: `--set backend.isph-numba.wall_contact=... wall_clearance=...`), "
                     "with the particles that crossed the plate"))
    return figs
