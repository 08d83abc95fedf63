"""Freezing runs: particles in three colours (liquid, frozen, wall) as the seed's
Fig. 8, an animation, the frozen fraction against time and the frozen layer along
a wall; for ``freezing_slope`` also L(t) beside the isothermal slope run's at the
same angle and spacing, when one is on disk."""
from __future__ import annotations

import json
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

from ..dataset import kind_codes
from ..metrics import freezing
from ..metrics.common import fluid
from ..plots import save as _save


PHASE_COLOURS = {"liquid": "tab:blue", "frozen": "tab:cyan", "wall": "0.45"}


def _phase_window(ds):
    """(x0, x1, y0, y1) [m] around the fluid over the whole run, three spacings of wall below."""
    f = fluid(ds)
    d = float(ds.attrs["spacing_m"])
    x, y = f["x"].values, f["y"].values
    return (float(np.nanmin(x)) - 4 * d, float(np.nanmax(x)) + 4 * d, float(np.nanmin(y)) - 4 * d,
            float(np.nanmax(y)) + 4 * d)


def _phase_scatter(ax, ds, k, window, s=1.0):
    kind = kind_codes(ds)
    x, y = ds["x"].values[k], ds["y"].values[k]
    f = ds["liquid_fraction"].values[k]
    inside = (x > window[0]) & (x < window[1]) & (y > window[2]) & (y < window[3])
    wall = (kind == 1) & inside
    frozen = (kind == 0) & (f < 0.5)
    liquid = (kind == 0) & ~frozen
    for name, sel in (("wall", wall), ("liquid", liquid), ("frozen", frozen)):
        ax.scatter(x[sel] * 1e3, y[sel] * 1e3, s=s, c=PHASE_COLOURS[name], lw=0, label=name)
    ax.set_xlim(window[0] * 1e3, window[1] * 1e3)
    ax.set_ylim(window[2] * 1e3, window[3] * 1e3)
    ax.text(0.995, 0.8, f"t = {ds['time'].values[k]:.2f} s", transform=ax.transAxes, ha="right", fontsize=8)
    ax.tick_params(labelsize=7)


def freezing_snapshots(ds: xr.Dataset, times: list[float], path: Path, title: str = "",
                       window: tuple[float, float, float, float] | None = None) -> Path:
    """Particles at the frames nearest ``times``, one row each, in three colours: liquid,
    frozen (liquid fraction < 1/2) and wall, as the seed's Fig. 8; axes in mm, not to
    scale (y stretched); ``window`` = (x0, x1, y0, y1) [m] (default: around the fluid)."""
    window = window or _phase_window(ds)
    n = len(times)
    fig, axes = plt.subplots(n, 1, figsize=(9, 0.95 * n + 0.8), sharex=True, squeeze=False)
    for ax, t in zip(axes[:, 0], times):
        _phase_scatter(ax, ds, int(np.argmin(np.abs(ds["time"].values - t))), window)
        ax.set_ylabel("y [mm]", fontsize=8)
    axes[0, 0].legend(fontsize=7, markerscale=5, loc="upper center", ncol=3, frameon=False)
    axes[-1, 0].set_xlabel("x [mm] (y stretched)")
    fig.suptitle(title or f"{ds.attrs.get('run_id', '')}: liquid, frozen and wall particles", fontsize=10)
    return _save(fig, path)


def freezing_animation(ds: xr.Dataset, path: Path, fps: int = 10,
                       window: tuple[float, float, float, float] | None = None) -> Path:
    """Every frame in the three colours of :func:`freezing_snapshots`, as a GIF
    (written to a temporary name and renamed)."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    window = window or _phase_window(ds)
    fig, ax = plt.subplots(figsize=(9, 1.8))

    def draw(k):
        ax.clear()
        _phase_scatter(ax, ds, k, window)
        ax.legend(fontsize=7, markerscale=5, loc="upper center", ncol=3, frameon=False)
        ax.set_xlabel("x [mm] (y stretched)", fontsize=8)

    anim = FuncAnimation(fig, draw, frames=ds.sizes["time"])
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.gif")
    anim.save(tmp, writer=PillowWriter(fps=fps), dpi=90)
    plt.close(fig)
    tmp.replace(path)
    return path


def freezing_front_against_isothermal(freezing_ds: xr.Dataset, isothermal_ds: xr.Dataset | None, exit_x: float,
                                      path: Path, title: str = "") -> Path:
    """L(t) = front - exit_x of a freezing run beside the isothermal run's (the slope
    case's front, :func:`sphbench.metrics.slope.front_series`)."""
    from ..metrics import slope

    fig, ax = plt.subplots(figsize=(6, 4))
    for ds, label in ((freezing_ds, "freezing (plate 0 K)"), (isothermal_ds, "isothermal")):
        if ds is None:
            continue
        t, xf = slope.front_series(ds)
        ax.plot(t, 1e3 * (xf - exit_x), label=f"{label}: {ds.attrs.get('run_id', '')}")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("L = front - tank exit [mm]")
    ax.legend(fontsize=7)
    if title:
        ax.set_title(title, fontsize=9)
    return _save(fig, path)


def freezing_history(ds: xr.Dataset, path: Path, times: list[float], wall_origin=(0.0, 0.0),
                     wall_direction=(1.0, 0.0), title: str = "", bins: int = 10) -> Path:
    """Frozen mass fraction against time (left) and the frozen-layer thickness along a
    wall at ``times``, in bins of ``bins`` spacings (right); see :mod:`sphbench.metrics.freezing`."""
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.5))
    ax1.plot(ds["time"].values, freezing.frozen_fraction(ds), "o-", ms=3)
    ax1.set_xlabel("t [s]")
    ax1.set_ylabel("frozen mass fraction")
    for t in times:
        k = int(np.argmin(np.abs(ds["time"].values - t)))
        s, th = freezing.frozen_layer_thickness(ds, k, wall_origin, wall_direction, bins=bins)
        ax2.plot(1e3 * s, 1e3 * th, label=f"t = {ds['time'].values[k]:.2f} s")
    ax2.set_xlabel("distance along the wall [mm]")
    ax2.set_ylabel("frozen layer thickness [mm]")
    ax2.legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    return _save(fig, path)


def _isothermal_partner(ds: xr.Dataset, slope_results: list[xr.Dataset]) -> xr.Dataset | None:
    """The newest finished isothermal ``slope`` run among ``slope_results`` at the same angle and
    spacing (guard dt)."""
    theta = json.loads(ds.attrs["resolved_parameters"])["physics"].get("gravity_angle_deg", 0.0)
    best = None
    for other in slope_results:
        phys = json.loads(other.attrs["resolved_parameters"])["physics"]
        if (abs(phys.get("gravity_angle_deg", 0.0) - theta) < 1e-9
                and abs(float(other.attrs["spacing_m"]) - float(ds.attrs["spacing_m"])) < 1e-12
                and int(json.loads(other.attrs["sweep_point"]).get("paper_dt", 0)) == 0):
            if best is None or other.attrs["created_utc"] > best.attrs["created_utc"]:
                best = other
    return best


def figures(case, results: list[xr.Dataset], out_dir: Path,
            companions: dict[str, list[xr.Dataset]] | None = None) -> list[tuple[Path, str]]:
    """The freezing cases' figures; the freezing slope's L(t) beside the isothermal slope's, which
    the report passes in ``companions["slope"]`` (``figures.COMPANIONS``)."""
    out = Path(out_dir)
    ds = max(results, key=lambda d: d.attrs.get("created_utc", ""))
    end = float(ds["time"].values[-1])
    times = [float(t) for t in np.linspace(0.0, end, 6)]
    figs = [(freezing_snapshots(ds, times, out / "freezing_snapshots.png"),
             "liquid (blue), frozen (cyan: liquid fraction < 1/2) and wall (grey) particles at six times, as the "
             "seed's Fig. 8 (y stretched); animation: freezing.gif")]
    freezing_animation(ds, out / "freezing.gif")
    figs.append((freezing_history(ds, out / "freezing_fraction_and_layer.png", times[1:],
                                  title="frozen mass fraction; frozen layer along the plate"),
                 "frozen mass fraction of the liquid against time (left) and the frozen-layer thickness (frozen "
                 "volume per unit length, 10-spacing bins) along the plate (right)"))
    if case.reference == "freezing_slope":
        iso = _isothermal_partner(ds, (companions or {}).get("slope", []))
        exit_x = float(json.loads(ds.attrs["resolved_parameters"])["parameters"].get("B", 0.0))
        figs.append((freezing_front_against_isothermal(ds, iso, exit_x, out / "freezing_front_L.png",
                                                       "L(t): freezing against isothermal"),
                     "front L(t) of the freezing run beside the isothermal slope run's at the same angle"
                     + ("" if iso is not None else " (no isothermal run on disk: `sphbench run slope --sweep "
                        "theta_deg=19.5 --sweep paper_dt=0`)")))
    return figs
