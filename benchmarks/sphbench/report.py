"""The report, made from the result files under ``reports/runs`` alone.

* ``write_report()`` (``sphbench bench`` and ``sphbench report``): every case
  on every backend in ``reports/index.html`` and ``reports/report.md`` (the
  same content; images in ``reports/figures/``), plus one tidy table of every
  metric of every run, ``reports/summary.csv`` and ``reports/summary.nc``.
  Sections: the matrix (what ran, reused, failed, was skipped and why), a
  summary table, per case its reference figures (:mod:`sphbench.figures`),
  speed against error, convergence, snapshots and every metric, the
  environment, stability.
* ``write_case_report(CASE)`` (``sphbench report CASE``): one case's table and
  figures in ``reports/CASE/``.

The latest result of each (run, backend, options, overrides) is used
(:mod:`sphbench.results`): a run with other options or overrides is shown
beside the case's own, labelled.
"""
from __future__ import annotations

import datetime as _dt
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from . import plots
from .cases import CaseError, case_names, load_case
from .dataset import metric_names, write_atomic
from .figures import COMPANIONS, FIGURES
from .provenance import REPO, environment
from .report_format import phase_profile, to_html, to_markdown
from .results import latest
from .runner import RUNS_DIR

REPORTS = REPO / "reports"
PERFORMANCE = {   # columns of every row that are not metrics: name -> units
    "wall_time_s": "s", "steps": "1", "particles": "1", "particle_steps": "1",
    "particle_steps_per_s": "s-1", "mean_correction_iterations": "1",
}


def latest_results(case_name: str, runs_dir: Path = RUNS_DIR) -> list[xr.Dataset]:
    """The newest result of each (run_id, backend, options, overrides) of a case, loaded; not the
    stability study's runs (its scaled time steps are in reports/stability)."""
    from .stability import is_study_run

    out = []
    for r in latest(runs_dir, case_name, by_options=True).values():
        if is_study_run(r.overrides):
            continue
        ds = xr.load_dataset(r.path)
        ds.attrs["path"] = str(r.path)
        out.append(ds)
    return out


def summary_rows(results: list[xr.Dataset]) -> list[dict]:
    rows = []
    for ds in results:
        sweep = json.loads(ds.attrs.get("sweep_point", "{}"))
        res = json.loads(ds.attrs["resolved_parameters"])["numerics"]
        opts = json.loads(ds.attrs.get("backend_options", "{}"))
        over = json.loads(ds.attrs.get("case_overrides", "[]") or "[]")
        steps, particles = int(ds.attrs["steps"]), int(ds.attrs["n_particles"])
        row = {
            "case": ds.attrs["case"], "run": ds.attrs["run_id"], "backend": ds.attrs["backend"],
            "options": ", ".join([f"{k}={v}" for k, v in sorted(opts.items())] + over) or "case defaults",
            "resolution": float(res.get("resolution", np.nan)), "spacing_m": float(ds.attrs["spacing_m"]),
            "revision": str(ds.attrs.get("git_revision", ""))[:8],
            "status": ds.attrs["status"], "wall_time_s": float(ds.attrs["wall_time_s"]),
            "steps": steps, "particles": particles, "particle_steps": steps * particles,
            "particle_steps_per_s": float(ds.attrs.get("info_particle_steps_per_s", np.nan)),
            "mean_correction_iterations": float(ds.attrs.get("info_mean_correction_iterations", np.nan)),
            "binding_dt_criterion": ds.attrs.get("info_binding_dt_criterion", ""),
            "profile": phase_profile({k[len("info_"):]: v for k, v in ds.attrs.items() if k.startswith("info_phase_")}),
            "compile_time_s": float(ds.attrs.get("compile_time_s", np.nan)),
            **({"capillary_force": ds.attrs["info_option_capillary_force"]}
               if "info_option_capillary_force" in ds.attrs else {}),
            "path": ds.attrs.get("path", ""),
            **{k: v for k, v in sweep.items() if k != "resolution"},
        }
        for m in metric_names(ds):
            row[m] = float(ds[m])
        gates = json.loads(ds.attrs.get("gates", "[]"))
        row["gates"] = "pass" if gates and all(g["passed"] for g in gates) else (
            "FAIL: " + ", ".join(g["metric"] for g in gates if not g["passed"]) if gates else "-")
        rows.append(row)
    for r, ds in zip(rows, results):
        r["label"] = r["backend"] if r["options"] == "case defaults" else f"{r['backend']} ({r['options']})"
        others = sorted(k for k in json.loads(ds.attrs.get("sweep_point", "{}")) if k != "resolution")
        r["line"] = ", ".join([r["label"], *(f"{k}={r[k]:g}" for k in others)])   # one line per curve in figures
    return sorted(rows, key=lambda r: (r["case"], r["backend"], r["options"], r["line"], r["resolution"]))


def _table(rows: list[dict], columns: list[str]) -> pd.DataFrame:
    return pd.DataFrame([{c: r.get(c, "") for c in columns} for r in rows], columns=columns)


def _snapshot_times(case, ds: xr.Dataset) -> list[float]:
    times = case.benchmark.get("snapshot_times")
    if times:
        return [float(t) for t in times]
    t = ds["time"].values
    return [float(t[int(round(k * (len(t) - 1) / 3))]) for k in range(4)]


def time_to_error(rows: list[dict], metric: str) -> pd.DataFrame | None:
    """Wall time to reach each error: for every error level that some finished run reached
    (its ``metric``, rounded to 3 significant figures), the wall time of each backend's
    cheapest finished run at or below it ('-' where none is; ' *' where that run fails one of
    the case's gates); None with fewer than two runs."""
    ok = [r for r in rows if r["status"] == "ok" and math.isfinite(r.get(metric, math.nan))
          and math.isfinite(r.get("wall_time_s", math.nan))]
    if len(ok) < 2:
        return None
    levels = sorted({float(f"{abs(r[metric]):.3g}") for r in ok}, reverse=True)
    labels = sorted({r["label"] for r in ok})
    table = []
    for level in levels:
        row = {metric: level}
        for label in labels:
            runs = [r for r in ok if r["label"] == label and float(f"{abs(r[metric]):.3g}") <= level]
            best = min(runs, key=lambda r: r["wall_time_s"]) if runs else None
            row[label] = "-" if best is None else \
                f"{best['wall_time_s']:.3g} s" + ("" if str(best.get("gates", "pass")) in ("pass", "-", "") else " *")
        table.append(row)
    return pd.DataFrame(table)


def _time_to_error_blocks(case, rows: list[dict]) -> list[tuple]:
    table = time_to_error(rows, case.primary_metric) if case.primary_metric else None
    if table is None:
        return []
    return [("p", f"Wall time to reach each {case.primary_metric} (|value| at or below the level; each backend's "
                  "cheapest finished run; wall time without compilation, on the machine of each run; "
                  "*: that run fails one of the case's gates):"),
            ("table", table)]


def case_figures(case, results: list[xr.Dataset], rows: list[dict], out_dir: Path,
                 runs_dir: Path = RUNS_DIR) -> list[tuple[Path, str]]:
    """Every figure of one case: its reference's (registry; with the latest results of its
    companion cases, ``figures.COMPANIONS``), speed against error, convergence, and a snapshot
    of the finest run of each backend."""
    ok = sorted((ds for ds in results if ds.attrs["status"] == "ok"), key=lambda d: -d.attrs["spacing_m"])
    ok_rows = [r for r in rows if r["status"] == "ok"]
    figs: list[tuple[Path, str]] = []
    if not ok:
        return figs
    if case.reference in COMPANIONS:
        companions = {name: [ds for ds in latest_results(name, runs_dir) if ds.attrs["status"] == "ok"]
                      for name in COMPANIONS[case.reference]}
        figs += FIGURES[case.reference](case, ok, out_dir, companions=companions)
    elif case.reference in FIGURES:
        figs += FIGURES[case.reference](case, ok, out_dir)
    metric = case.primary_metric
    if metric and any(math.isfinite(r.get(metric, math.nan)) for r in ok_rows):
        figs.append((plots.speed_against_error(ok_rows, metric, out_dir / "speed_against_error.png",
                                               f"{case.name}: cost against {metric}"),
                     f"speed against error: wall time (left; machine-dependent) and particle-steps (right) "
                     f"against {metric}, one line per backend across resolutions (labelled), log axes; "
                     "dashed: the Pareto front (no run both cheaper and more accurate)"))
        path, orders = plots.convergence(ok_rows, metric, out_dir / "convergence.png", f"{case.name}: convergence")
        said = "; ".join(f"{k}: {v:.2f}" for k, v in orders.items() if math.isfinite(v)) or "one resolution only"
        figs.append((path, f"convergence: {metric} against the initial particle spacing, log axes, with the "
                           f"least-squares order of each line ({said})"))
    for label in sorted({ds.attrs["backend"] for ds in ok}):
        finest = min((ds for ds in ok if ds.attrs["backend"] == label), key=lambda d: d.attrs["spacing_m"])
        path = out_dir / f"snapshots_{label}.png"
        figs.append((plots.snapshots(finest, _snapshot_times(case, finest), path, color="p",
                                     title=f"{plots.run_label(finest)}: pressure"),
                     f"particles of {plots.run_label(finest)} (the finest finished run of the backend), "
                     "fluid coloured by pressure, walls grey"))
    return figs


# ---------------------------------------------------------------- one case (sphbench report CASE)

def write_case_report(case_name: str, runs_dir: Path = RUNS_DIR, out_dir: Path | None = None) -> Path:
    out = (out_dir or REPORTS) / case_name
    results = latest_results(case_name, runs_dir)
    if not results:
        raise FileNotFoundError(f"no results for case '{case_name}' under {runs_dir}; run `sphbench run {case_name} --all` first")
    out.mkdir(parents=True, exist_ok=True)
    rows = summary_rows(results)
    df = pd.DataFrame(rows).drop(columns=["label", "line", "path"])
    df.to_csv(out / "summary.csv", index=False)
    figs = case_figures(load_case(case_name), results, rows, out, runs_dir)
    blocks = [("h1", f"{case_name}: results"), ("table", df)]
    blocks += _time_to_error_blocks(load_case(case_name), rows)
    blocks += [("figure", p.name, c) for p, c in figs]
    (out / "summary.md").write_text(to_markdown(blocks))
    return out


# ---------------------------------------------------------------- the whole report

def tidy_table(rows: list[dict], results: list[xr.Dataset]) -> pd.DataFrame:
    """One row per (run, quantity): every metric of every run, and its cost figures."""
    units = {}
    for ds in results:
        units.update({m: ds[m].attrs.get("units", "") for m in metric_names(ds)})
    ident = ("case", "run", "backend", "options", "resolution", "spacing_m", "revision", "status")
    out = []
    for r in rows:
        names = [k for k in r if k in units] + list(PERFORMANCE)
        for name in names:
            out.append({**{k: r[k] for k in ident}, "quantity": name, "value": float(r[name]),
                        "units": units.get(name, PERFORMANCE.get(name, ""))})
    return pd.DataFrame(out, columns=[*ident, "quantity", "value", "units"])


def _tidy_dataset(tidy: pd.DataFrame) -> xr.Dataset:
    ds = xr.Dataset.from_dataframe(tidy.reset_index(drop=True).rename_axis("row"))
    for name in ds.variables:
        ds[name].attrs.update(units="1", long_name=name.replace("_", " "))
    ds["value"].attrs.update(units="see variable 'units'", long_name="value of the quantity in its units")
    ds["spacing_m"].attrs.update(units="m", long_name="initial particle spacing")
    ds.attrs.update(title="sphbench: every metric of every run (tidy: one row per run and quantity)",
                    created_utc=_dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"))
    return ds


def _rel(path: Path, base: Path) -> str:
    import os

    return os.path.relpath(path, base)


def _environment_table(results: list[xr.Dataset]) -> pd.DataFrame:
    keys = ("machine_cpu", "machine_cores", "python_version", "numba_version", "numpy_version", "numba_threads",
            "git_revision")
    seen: dict[tuple, list] = {}
    for ds in results:
        k = tuple(str(ds.attrs.get(x, "")) for x in keys)
        seen.setdefault(k, []).append(str(ds.attrs.get("created_utc", "")))
    rows = [{**dict(zip(keys, k)), "runs": len(v), "first": min(v), "last": max(v)} for k, v in seen.items()]
    return pd.DataFrame(rows)


def write_report(cases: list[str] | None = None, runs_dir: Path = RUNS_DIR, out_dir: Path | None = None,
                 ledger: dict | None = None) -> Path:
    """Write index.html, report.md, summary.csv, summary.nc and figures/ under ``out_dir``:
    every case file's results, and those of ``cases`` (names or paths of other case files)."""
    out = Path(out_dir or REPORTS)
    fig_dir = out / "figures"
    out.mkdir(parents=True, exist_ok=True)
    ledger = ledger or {}
    names = [*case_names(), *(cases or [])]      # every case file, and any other case (a path) asked for
    now = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    host = environment(sample_load=False)
    blocks: list[tuple] = [("h1", "sphbench report"),
                           ("p", f"Made {now} from the result files under `{_rel(Path(runs_dir), out)}` "
                                 f"(checkout at revision {host['git_revision']}). Every number below is read "
                                 "from those netCDF files.")]
    blocks.append(("links", [("report.md", "report.md"), ("summary.csv (tidy: every metric of every run)",
                                                          "summary.csv"), ("summary.nc", "summary.nc")]))
    all_rows, all_results, sections = [], [], []
    for name in names:
        try:
            case = load_case(name)
        except CaseError:
            case = None
        name = case.name if case else name
        if any(n == name for n, *_ in sections):
            continue
        results = latest_results(name, runs_dir)
        rows = summary_rows(results) if results else []
        all_rows += rows
        all_results += results
        sections.append((name, case, results, rows))

    # the matrix
    blocks.append(("h2", "Matrix"))
    if ledger:
        outs = ledger.get("outcomes", [])
        blocks.append(("p", f"Last `sphbench bench`: the {ledger.get('level', '?')} matrix, {len(outs)} runs "
                            f"({sum(o['reused'] for o in outs)} reused, "
                            f"{sum(o['status'] != 'ok' for o in outs)} not ok) on {ledger.get('cluster', '?')}, "
                            f"{ledger.get('wall_time_s', float('nan')):.0f} s from {ledger.get('started_utc', '?')}."))
        blocks.append(("table", pd.DataFrame([{
            "case": o["case"], "run": o["run_id"], "backend": o["backend"], "status": o["status"],
            "reused": "yes" if o["reused"] else "no", "wall_time_s": o["wall_time_s"],
            "particle_steps": o["particle_steps"], "diagnostic": o["message"][:300]} for o in outs])))
        if ledger.get("skipped"):
            blocks.append(("p", "Not run (the backend lacks what the case needs):"))
            blocks.append(("table", pd.DataFrame(ledger["skipped"])))
    else:
        blocks.append(("p", "No `sphbench bench` ledger under the runs folder: the report shows whatever results are there."))

    # summary
    blocks.append(("h2", "Summary"))
    if all_rows:
        for r in all_rows:
            case = next((c for n, c, _, _ in sections if c is not None and c.name == r["case"]), None)
            r["error_metric"] = case.primary_metric if case else ""
            r["error"] = r.get(r["error_metric"], np.nan) if r["error_metric"] else np.nan
        blocks.append(("table", _table(all_rows, ["case", "label", "run", "status", "error_metric", "error", "gates",
                                                  "wall_time_s", "steps", "particles", "particle_steps_per_s",
                                                  "mean_correction_iterations", "binding_dt_criterion", "profile",
                                                  "revision"])))
        blocks.append(("p", "wall_time_s is the run without compilation (compile_time_s, in the result files); "
                            "profile: the share of the run's wall time in each phase of the backend's step loop."))
    else:
        blocks.append(("p", f"No results yet: run `sphbench bench` (results go to {runs_dir})."))

    # cases
    for name, case, results, rows in sections:
        blocks.append(("h2", f"Case {name}"))
        if case is None:
            blocks.append(("p", f"case file '{name}' not found; its results are listed in the summary"))
        if case is not None and case.description:
            blocks.append(("p", case.description + (f" Reference: `{case.reference}`." if case.reference else "")))
        if not rows:
            blocks.append(("p", "No results for this case."))
            continue
        metrics = [m for m in dict.fromkeys(k for ds in results for k in metric_names(ds))]
        blocks.append(("table", _table(rows, ["label", "run", "status", "gates", *metrics])))
        if case is not None:
            blocks += _time_to_error_blocks(case, rows)
            for path, caption in case_figures(case, results, rows, fig_dir / name, runs_dir):
                blocks.append(("figure", _rel(path, out), caption))
        blocks.append(("links", [(Path(r["path"]).name, _rel(Path(r["path"]), out)) for r in rows if r["path"]]))

    # environment and stability
    blocks.append(("h2", "Environment"))
    blocks.append(("p", f"This report was made on {host['machine_cpu']} ({host['machine_cores']} cores), Python "
                        f"{host['python_version']}, numba {host['numba_version']}, numpy {host['numpy_version']}, "
                        f"revision {host['git_revision']}, {now}. The runs were made on:"))
    if all_results:
        blocks.append(("table", _environment_table(all_results)))
    blocks.append(("h2", "Stability"))
    unstable = [r for r in all_rows if r["status"] != "ok"]
    failed = [o for o in ledger.get("outcomes", []) if o["status"] == "failed"]
    study = out / "stability" / "stability.json"
    if study.is_file():
        blocks.append(("p", "The time-step sweeps (`sphbench stability`, part of `make benchmarks`): each case that "
                            "declares `[benchmark] stability_dt_factors` at its nominal dt times each factor, until "
                            "it breaks (typed: what broke, when). The whole study: "
                            f"`{_rel(study.parent / 'summary.md', out)}`."))
        blocks.append(("table", pd.DataFrame(json.loads(study.read_text()))))
        if (study.parent / "dt_sweep.png").is_file():
            blocks.append(("figure", _rel(study.parent / "dt_sweep.png", out),
                           "error (top) and wall time (bottom) against dt over the nominal, per case and backend; "
                           "dotted: the first dt that broke"))
    else:
        blocks.append(("p", "No stability study yet: `sphbench stability` (run by `make benchmarks`)."))
    blocks.append(("p", f"{len(unstable)} result file(s) of a run that did not finish cleanly, "
                        f"{len(failed)} run(s) of the last matrix that left no result."))
    if unstable:
        blocks.append(("table", _table(unstable, ["case", "label", "run", "status", "steps", "revision"])))

    tidy = tidy_table(all_rows, all_results)
    tidy.to_csv(out / "summary.csv", index=False)
    write_atomic(_tidy_dataset(tidy), out / "summary.nc")
    (out / "report.md").write_text(to_markdown(blocks))
    (out / "index.html").write_text(to_html(blocks, "sphbench report"))
    return out / "index.html"
