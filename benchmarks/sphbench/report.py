"""Tables and figures of one case's results, read back from ``reports/runs``.

``sphbench report CASE`` gathers the newest result of every (run, backend)
of the case, writes ``reports/CASE/summary.csv`` and ``summary.md`` (metrics,
wall time, steps, particle-steps/s, correction iterations, gate status) and
the case's figures.  All numbers come from the netCDF files.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from . import plots
from .cases import load_case
from .dataset import metric_names
from .provenance import REPO
from .runner import RUNS_DIR

REPORTS = REPO / "reports"


def latest_results(case_name: str, runs_dir: Path = RUNS_DIR) -> list[xr.Dataset]:
    """The newest result file of each (run_id, backend, options) of a case."""
    newest: dict[tuple, tuple[str, xr.Dataset]] = {}
    for path in sorted((runs_dir / case_name).glob("*/*.nc")):
        ds = xr.load_dataset(path)
        ds.attrs["path"] = str(path)
        key = (ds.attrs["run_id"], ds.attrs["backend"], ds.attrs.get("backend_options", ""))
        if key not in newest or ds.attrs["created_utc"] > newest[key][0]:
            newest[key] = (ds.attrs["created_utc"], ds)
    return [v[1] for v in newest.values()]


def summary_rows(results: list[xr.Dataset]) -> list[dict]:
    rows = []
    for ds in results:
        sweep = json.loads(ds.attrs.get("sweep_point", "{}"))
        res = json.loads(ds.attrs["resolved_parameters"])["numerics"]
        opts = json.loads(ds.attrs.get("backend_options", "{}"))
        row = {
            "run": ds.attrs["run_id"], "backend": ds.attrs["backend"],
            "options": ", ".join(f"{k}={v}" for k, v in sorted(opts.items())) or "case defaults",
            "resolution": float(res.get("resolution", np.nan)), "spacing_m": float(ds.attrs["spacing_m"]),
            "revision": str(ds.attrs.get("git_revision", ""))[:8],
            "status": ds.attrs["status"], "wall_time_s": float(ds.attrs["wall_time_s"]),
            "steps": int(ds.attrs["steps"]), "particles": int(ds.attrs["n_particles"]),
            "particle_steps_per_s": float(ds.attrs.get("info_particle_steps_per_s", np.nan)),
            "mean_correction_iterations": float(ds.attrs.get("info_mean_correction_iterations", np.nan)),
            "binding_dt_criterion": ds.attrs.get("info_binding_dt_criterion", ""),
            **{k: v for k, v in sweep.items() if k != "resolution"},
        }
        for m in metric_names(ds):
            row[m] = float(ds[m])
        gates = json.loads(ds.attrs.get("gates", "[]"))
        row["gates"] = "pass" if gates and all(g["passed"] for g in gates) else (
            "FAIL: " + ", ".join(g["metric"] for g in gates if not g["passed"]) if gates else "-")
        rows.append(row)
    for r in rows:
        r["label"] = r["backend"] if r["options"] == "case defaults" else f"{r['backend']} ({r['options']})"
    return sorted(rows, key=lambda r: (r["backend"], r["options"], r["resolution"]))


def _markdown(df: pd.DataFrame) -> str:
    cols = list(df.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, r in df.iterrows():
        cells = []
        for c in cols:
            v = r[c]
            cells.append(f"{v:.4g}" if isinstance(v, (float, np.floating)) else str(v))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_case_report(case_name: str, runs_dir: Path = RUNS_DIR, out_dir: Path | None = None) -> Path:
    out = (out_dir or REPORTS) / case_name
    out.mkdir(parents=True, exist_ok=True)
    results = latest_results(case_name, runs_dir)
    if not results:
        raise FileNotFoundError(f"no results for case '{case_name}' under {runs_dir}; run `sphbench run {case_name} --all` first")
    rows = summary_rows(results)
    df = pd.DataFrame(rows).drop(columns=["label"])
    df.to_csv(out / "summary.csv", index=False)
    md = [f"# {case_name}: results", "", _markdown(df), ""]
    case = load_case(case_name)
    ok = [ds for ds in results if ds.attrs["status"] == "ok"]
    figures = []
    if case.reference == "dam_break" and ok:
        figures.append(plots.dam_break_front(sorted(ok, key=lambda d: d.attrs["spacing_m"], reverse=True),
                                             out / "front.png"))
        figures.append(plots.speed_against_error(rows, "front_rms_rel_dev", out / "speed_against_error.png",
                                                 "dam break: wall time against front error"))
        mid = min(ok, key=lambda d: abs(json.loads(d.attrs["resolved_parameters"])["numerics"].get("resolution", 0) - 40))
        figures.append(plots.snapshots(mid, [0.0, 0.05, 0.1, 0.15], out / "snapshots.png", color="p",
                                       title=f"{mid.attrs['run_id']} on {mid.attrs['backend']}: pressure"))
    if case.reference == "hydrostatic" and ok:
        run0 = case.runs()[0]
        for ds in ok:
            tag = ds.attrs["run_id"].split("[")[-1].rstrip("]").replace("=", "")
            figures.append(plots.hydrostatic_profile(ds, run0, out / f"pressure_profile_{ds.attrs['backend']}_{tag}.png"))
        figures.append(plots.speed_against_error(rows, "pressure_l2_of_time_mean", out / "speed_against_error.png",
                                                 "hydrostatic: wall time against pressure error"))
    if case.reference in ("slope", "drop") and ok:
        from .slope_figures import case_figures
        pairs = [(ds, case.runs(json.loads(ds.attrs.get("sweep_point", "{}")))[0]) for ds in ok]
        more, lines = case_figures(case.reference, pairs, out)
        figures += more
        md += lines + [""]
    md += [f"![{f.stem}]({f.name})" for f in figures]
    (out / "summary.md").write_text("\n".join(md) + "\n")
    return out
