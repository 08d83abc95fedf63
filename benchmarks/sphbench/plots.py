"""Generic figures made from result datasets (never from a backend directly): particle
snapshots, speed against error, convergence.  The figures that compare a case with
its own reference are in :mod:`sphbench.figures`, one module per reference."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402

import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from .dataset import kind_codes  # noqa: E402



def save(fig, path: Path) -> Path:
    """Write ``fig`` as a PNG (folders made as needed) and close it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def run_label(ds: xr.Dataset) -> str:
    """'isph-numba, resolution=40 (variant=literal)': backend, sweep point, non-default options, overrides."""
    opts = json.loads(ds.attrs.get("backend_options", "{}") or "{}")
    over = json.loads(ds.attrs.get("case_overrides", "[]") or "[]")
    extra = ", ".join([f"{k}={v}" for k, v in sorted(opts.items())] + list(over))
    point = ds.attrs["run_id"].split("[", 1)[1].rstrip("]") if "[" in ds.attrs["run_id"] else ""
    return ", ".join(x for x in (ds.attrs["backend"], point) if x) + (f" ({extra})" if extra else "")


def snapshots(ds: xr.Dataset, times: list[float], path: Path, color: str = "p",
              title: str = "", clim: tuple[float, float] | None = None) -> Path:
    """Particles at the frames nearest ``times``, fluid coloured by ``color``, walls grey."""
    n = len(times)
    fig, axes = plt.subplots(1, n, figsize=(3.6 * n, 3.0), squeeze=False)
    kind = kind_codes(ds)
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
    return save(fig, path)


def _lines(rows: list[dict], error_key: str) -> dict[str, list[dict]]:
    """Rows with a finite, positive error, grouped into one line per ``line`` label, by resolution."""
    out: dict[str, list[dict]] = {}
    for r in rows:
        e = r.get(error_key, np.nan)
        if isinstance(e, (int, float)) and math.isfinite(e) and e > 0:
            out.setdefault(r.get("line", r["backend"]), []).append(r)
    return {k: sorted(v, key=lambda r: r["spacing_m"], reverse=True) for k, v in sorted(out.items())}


def _log_axes(ax, span: float = 2.5) -> None:
    """Log axes labelled at 1, 2, 5 x 10^k, each spanning at least a factor ``span``, so that
    a narrow range still shows labelled ticks (and no overlapping minor labels)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    ax.set_xscale("log")
    ax.set_yscale("log")
    for axis, (lo, hi), setter in ((ax.xaxis, ax.get_xlim(), ax.set_xlim), (ax.yaxis, ax.get_ylim(), ax.set_ylim)):
        if lo > 0 and hi / lo < span:
            mid = math.sqrt(lo * hi)
            setter(mid / math.sqrt(span), mid * math.sqrt(span))
        axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        axis.set_minor_formatter(NullFormatter())


def pareto_front(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """The points no other point beats on both coordinates (smaller is better), sorted."""
    return sorted(p for p in points if not any(q[0] <= p[0] and q[1] <= p[1] and q != p for q in points))


def speed_against_error(rows: list[dict], error_key: str, path: Path, title: str = "") -> Path:
    """Cost against an error metric: wall time (left) and particle-steps (right), one line per
    backend (and option set) across resolutions, annotated by resolution, log axes, the
    Pareto front (no run both cheaper and more accurate) dashed."""
    fig, axes = plt.subplots(1, 2, figsize=(9.5, 3.8))
    lines = _lines(rows, error_key)
    for ax, cost, name in ((axes[0], "wall_time_s", "wall time [s]"), (axes[1], "particle_steps", "particle-steps")):
        pts = []
        for label, rs in lines.items():
            e = [r[error_key] for r in rs]
            c = [r[cost] for r in rs]
            ax.plot(e, c, "o-", label=label)
            pts += list(zip(e, c))
            for r in rs:
                ax.annotate(f"{r['resolution']:g}", (r[error_key], r[cost]), textcoords="offset points",
                            xytext=(4, 4), fontsize=7)
        front = pareto_front(pts)
        if front:
            fe, fc = zip(*front)
            ax.plot(fe, fc, "k--", lw=0.8, alpha=0.6, label="Pareto front")
        _log_axes(ax)
        ax.set_xlabel(error_key)
        ax.set_ylabel(name)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    return save(fig, path)


def convergence_order(spacings, errors) -> float:
    """The least-squares slope of log(error) against log(spacing): error ~ spacing^order."""
    if len(spacings) < 2:
        return float("nan")
    return float(np.polyfit(np.log(spacings), np.log(errors), 1)[0])


def convergence(rows: list[dict], error_key: str, path: Path, title: str = "") -> tuple[Path, dict[str, float]]:
    """Error against spacing, one line per backend (and option set), log axes, with the fitted
    order of each line (needs two resolutions or more).  Returns the path and the orders."""
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    orders = {}
    for label, rs in _lines(rows, error_key).items():
        d = [r["spacing_m"] for r in rs]
        e = [r[error_key] for r in rs]
        orders[label] = convergence_order(d, e)
        shown = f"{label}: order {orders[label]:.2f}" if math.isfinite(orders[label]) else f"{label}: one resolution"
        ax.plot(d, e, "o-", label=shown)
    _log_axes(ax)
    spacings = sorted({r["spacing_m"] for rs in _lines(rows, error_key).values() for r in rs})
    if spacings:            # label the spacings that were run (a narrow range gets crowded labels otherwise)
        from matplotlib.ticker import FixedLocator, FuncFormatter

        ax.xaxis.set_major_locator(FixedLocator(spacings))
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:.3g}"))
    ax.set_xlabel("initial particle spacing [m]")
    ax.set_ylabel(error_key)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    if title:
        ax.set_title(title, fontsize=10)
    return save(fig, path), orders
