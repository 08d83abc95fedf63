"""Figures made from result datasets (never from a backend directly)."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import json  # noqa: E402

import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from .metrics.common import fluid  # noqa: E402


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


def snapshots(ds: xr.Dataset, times: list[float], path: Path, color: str = "p",
              title: str = "", clim: tuple[float, float] | None = None) -> Path:
    """Particles at the frames nearest ``times``, fluid coloured by ``color``, walls grey."""
    n = len(times)
    fig, axes = plt.subplots(1, n, figsize=(3.6 * n, 3.0), squeeze=False)
    kind = ds["kind"].values
    vals = ds[color].values[:, kind == 0]
    lo, hi = clim if clim else (np.nanpercentile(vals, 1), np.nanpercentile(vals, 99))
    sc = None
    for ax, t in zip(axes[0], times):
        k = int(np.argmin(np.abs(ds["time"].values - t)))
        x, y = ds["x"].values[k], ds["y"].values[k]
        ax.scatter(x[kind == 1], y[kind == 1], s=1, c="0.6", lw=0)
        sc = ax.scatter(x[kind == 0], y[kind == 0], s=1.5, c=ds[color].values[k][kind == 0],
                        cmap="viridis", vmin=lo, vmax=hi, lw=0)
        ax.set_aspect("equal")
        fx, fy = x[kind == 0], y[kind == 0]
        pad = 3 * float(ds.attrs.get("spacing_m", 0.0))
        ax.set_xlim(fx.min() - pad, fx.max() + pad)
        ax.set_ylim(fy.min() - pad, fy.max() + pad)
        ax.set_title(f"t = {ds['time'].values[k]:.3f} s", fontsize=9)
        ax.set_xlabel("x [m]")
    axes[0][0].set_ylabel("y [m]")
    if sc is not None:
        cb = fig.colorbar(sc, ax=axes[0].tolist(), shrink=0.8)
        cb.set_label(f"{ds[color].attrs.get('long_name', color)} [{ds[color].attrs.get('units', '')}]")
    if title:
        fig.suptitle(title, fontsize=10)
    return _save(fig, path)


def speed_against_error(rows: list[dict], error_key: str, path: Path, title: str = "") -> Path:
    """Wall time against an error metric, one line per backend (and option set: ``label``),
    annotated by resolution, log axes, Pareto front (no run both faster and more accurate) marked."""
    fig, ax = plt.subplots(figsize=(5.5, 4))
    labels = sorted({r.get("label", r["backend"]) for r in rows})
    for b in labels:
        rs = sorted((r for r in rows if r.get("label", r["backend"]) == b and np.isfinite(r.get(error_key, np.nan))),
                    key=lambda r: r["resolution"])
        if not rs:
            continue
        e = [r[error_key] for r in rs]
        w = [r["wall_time_s"] for r in rs]
        ax.plot(e, w, "o-", label=b)
        for r in rs:
            ax.annotate(f"{r['resolution']:g}", (r[error_key], r["wall_time_s"]), textcoords="offset points",
                        xytext=(4, 4), fontsize=8)
    pts = [(r[error_key], r["wall_time_s"]) for r in rows if np.isfinite(r.get(error_key, np.nan))]
    front = [p for p in pts if not any(q[0] <= p[0] and q[1] <= p[1] and q != p for q in pts)]
    if front:
        fe, fw = zip(*sorted(front))
        ax.plot(fe, fw, "k--", lw=0.8, alpha=0.6, label="Pareto front")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(error_key)
    ax.set_ylabel("wall time [s]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title, fontsize=10)
    return _save(fig, path)


def dam_break_front(datasets: list[xr.Dataset], path: Path) -> Path:
    """Z(T) of each run over Martin & Moyce (n^2 = 2) and the Ritter front."""
    from sphbench.reference_data import martin_moyce

    fig, ax = plt.subplots(figsize=(5.5, 4))
    exp = martin_moyce.load_front("figure3")
    st = martin_moyce.load_front("stations")
    for ds in datasets:
        opts = json.loads(ds.attrs.get("backend_options", "{}"))
        extra = ", ".join(f"{k}={v}" for k, v in sorted(opts.items()))
        label = f"{ds.attrs['backend']}, {ds.attrs['run_id'].split('[')[-1].rstrip(']')}" + (f" ({extra})" if extra else "")
        ax.plot(ds["front_T"], ds["front_Z"], "-", lw=1.2, label=label)
    ax.plot(exp["T"], exp["Z"], "ks", ms=4, label="Martin & Moyce 1952 (Fig. 3)")
    ax.plot(st["T"], st["Z"], "k^", ms=4, mfc="none", label="Martin & Moyce 1952 (stations)")
    T = np.linspace(0, float(exp["T"].max()), 50)
    ax.plot(T, martin_moyce.ritter_front(T), "k:", lw=1, label="Ritter Z = 1 + 2T (upper bound)")
    ax.set_xlabel("T = n t sqrt(g/a)")
    ax.set_ylabel("Z = x/a")
    ax.set_ylim(0.8, None)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return _save(fig, path)


def hydrostatic_profile(ds: xr.Dataset, run, path: Path) -> Path:
    """Time-mean pressure against height, with p = rho0 g (H - y)."""
    import json

    block = run.geometry["fluid"][0]
    H = block["size"][1]
    rho0 = json.loads(ds.attrs["materials"])[0]["density"]
    g = float(run.physics["gravity"])
    t0, t1 = run.case.metrics.get("window", [float(ds["time"][-1]) - 1, float(ds["time"][-1])])
    t = ds["time"].values
    w = fluid(ds.isel(time=np.flatnonzero((t >= t0) & (t <= t1))))
    y = w["y"].values.mean(axis=0) - block["origin"][1]
    p = w["p"].values.mean(axis=0)
    fig, ax = plt.subplots(figsize=(4, 4))
    ax.plot(p / (rho0 * g * H), y / H, ".", ms=2, alpha=0.5, label=f"{ds.attrs['backend']}, time mean")
    yy = np.linspace(0, 1, 20)
    ax.plot(1 - yy, yy, "k-", label="rho0 g (H - y)")
    ax.set_xlabel("p / (rho0 g H)")
    ax.set_ylabel("y / H")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def stefan_front_and_profile(datasets: list[xr.Dataset], path: Path, title: str = "") -> Path:
    """Stefan case: front s(t) of each run against the Neumann solution (left) and the
    temperature profile at the final time (right, particles against the exact profile).

    ``datasets``: results of the ``stefan`` case (e.g. one per resolution), each labelled
    by its spacing; the reference is rebuilt from each dataset's own provenance.
    """
    from .metrics import stefan

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
    ref = None
    for ds in sorted(datasets, key=lambda d: -float(d.attrs["spacing_m"])):
        run = stefan.run_of(ds)
        ref = stefan.reference(run)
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


PHASE_COLOURS = {"liquid": "tab:blue", "frozen": "tab:cyan", "wall": "0.45"}


def _phase_window(ds):
    """(x0, x1, y0, y1) [m] around the fluid over the whole run, three spacings of wall below."""
    f = fluid(ds)
    d = float(ds.attrs["spacing_m"])
    x, y = f["x"].values, f["y"].values
    return (float(np.nanmin(x)) - 4 * d, float(np.nanmax(x)) + 4 * d, float(np.nanmin(y)) - 4 * d,
            float(np.nanmax(y)) + 4 * d)


def _phase_scatter(ax, ds, k, window, s=1.0):
    kind = ds["kind"].values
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
    from .metrics import slope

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
    from .metrics import freezing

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
