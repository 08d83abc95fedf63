"""The stability study: each case that declares ``[benchmark] stability_dt_factors`` is run at
its nominal time step times each factor, on every backend that supports its physics, until
it breaks; the study says the largest stable dt over the nominal, what broke first (the
typed blow-up criterion, its step and time), and the error and wall time at every dt (the
cheapest stable run is what a user wants to know).

A point of the study is an ordinary run with the override ``numerics.dt = "F * (nominal)"``
(so it is content-addressed and reused like any other experiment, and never stands for a
matrix point).  ``wcsph-numba`` takes the case's dt as an upper bound only (its step adapts
to its own limits), so its sweep measures where that cap stops mattering.

``sphbench stability`` writes ``reports/stability/summary.md`` (the map), ``summary.csv``
and ``dt_sweep.png`` (error and wall time against dt over the nominal).
"""
from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

from .cases import Case, case_names, load_case
from .matrix import _backend, sweep_runs
from .provenance import REPO
from .solvers import registry

STABILITY_DIR = REPO / "reports" / "stability"


#: statuses of a run whose simulation finished (a metrics failure is not an instability)
RAN = ("ok", "metrics-failed")


@dataclass
class StabilityPoint:
    case: str
    backend: str
    run_id: str
    factor: float
    status: str
    criterion: str          # what broke ("" for a run that finished)
    time_s: float           # when it broke (nan if it did not)
    step: int
    error_metric: str
    error: float
    wall_time_s: float
    path: str
    dt_limits_broken: str = ""   # the backend's named dt limits the run's dt exceeded (info dt_criteria_broken)


def is_study_run(overrides) -> bool:
    """Whether a result's case overrides (a list, or its JSON) mark it as a point of this study
    (its scaled ``numerics.dt``): such runs belong to ``reports/stability``, not to a case's report."""
    if isinstance(overrides, str):
        try:
            overrides = json.loads(overrides or "[]")
        except ValueError:
            return False
    return any(isinstance(o, str) and re.match(r'numerics\.dt="[0-9.eE+-]+ \* \(', o) for o in overrides)


def _nominal_dt(case: Case) -> str:
    dt = case.raw["numerics"]["dt"]
    return " ".join(str(dt).split()) if isinstance(dt, str) else repr(float(dt))


@dataclass
class Study:
    """One dt sweep: a case (or a hard variant of it: the case with a few overrides) at its
    study point, over its dt factors, on the backends it names (None: every one that fits)."""
    label: str              # the case's name, or 'CASE:VARIANT'
    case: Case
    factors: list
    backends: list | None
    error_metric: str
    why: str


def studies(case: Case) -> list[Study]:
    """The case's own dt sweep (when it declares ``stability_dt_factors``) and one per entry of
    ``[benchmark.stability_variants]`` (each with its own overrides, backends, metric, factors)."""
    out = []
    own = case.benchmark.get("stability_dt_factors")
    if own:
        out.append(Study(case.name, case, list(own), None, case.primary_metric, "the case as it is"))
    for name, v in (case.benchmark.get("stability_variants") or {}).items():
        try:
            variant = load_case(str(case.path), [*case.overrides, *v["set"]])
        except Exception as exc:  # noqa: BLE001 -- name the variant in the one-line error
            from .cases import CaseError
            raise CaseError(f"{case.path}: [benchmark.stability_variants.{name}] set: {exc}") from None
        out.append(Study(f"{case.name}:{name}", variant, list(v.get("dt_factors") or own or [1.0]),
                         list(v["backends"]) if v.get("backends") else None,
                         v.get("error_metric") or variant.primary_metric, v["why"]))
    return out


def study_runs(case: Case, factors: list | None = None) -> list[tuple[float, object]]:
    """(factor, RunSpec) of the case's stability study: its ``stability_point`` (else its
    quick point, else its first run) at every factor of the nominal dt (``factors``, else
    the declared ones)."""
    factors = factors or case.benchmark.get("stability_dt_factors")
    if not factors:
        return []
    chosen = case.benchmark.get("stability_point")
    if chosen:
        point = dict(case.runs()[0].sweep_point)
        point.update({k: v[0] for k, v in chosen.items()})
    else:
        base = sweep_runs(case, "quick") or case.runs()[:1]
        point = dict(base[0].sweep_point)
    from .cases import CaseError

    out = []
    for f in factors:
        try:
            scaled = load_case(str(case.path), [*case.overrides, f'numerics.dt="{float(f)!r} * ({_nominal_dt(case)})"'])
            out.append((float(f), scaled.runs(point)[0]))
        except CaseError as exc:     # e.g. a dt longer than the output interval: the case refuses it
            out.append((float(f), exc))
    return out


def run_study(cases: list[str] | None = None, backends: list[str] | None = None, runs_dir: Path | None = None,
              progress: bool = False, stream=None) -> list[StabilityPoint]:
    """Run (or reuse) every point of every declared study, in this process, in order of the
    factor; after the first factor that breaks, the larger ones of that case and backend
    are not run (they are recorded as not run)."""
    from .distributed_runs import is_complete
    from .runner import RUNS_DIR, run_one

    runs_dir = Path(runs_dir or RUNS_DIR)
    points: list[StabilityPoint] = []
    for name in cases or case_names():
        base = name if isinstance(name, Case) else load_case(name)
        for st in studies(base):
            case = st.case
            study = study_runs(case, st.factors)
            if not study:
                continue
            for entry in backends or list(registry.available()) + list(registry.experimental()):
                backend = _backend(entry)
                if set(case.raw["physics"]["modules"]) - set(backend.supports):
                    continue            # the backend lacks a module the case needs: not in its study
                if st.backends is not None and backend.name not in st.backends:
                    continue
                follows = getattr(backend, "follows_case_dt", True)
                if callable(follows):   # it depends on the backend's options in the case (and the variant)
                    follows = follows(dict(case.raw.get("backend", {}).get(backend.name, {})))
                if not follows:
                    continue            # its dt is its own: a dt sweep would run the same thing over
                points += _sweep(st, backend, study, runs_dir, progress, stream, is_complete, run_one)
    return points


def _sweep(st: Study, backend, study, runs_dir, progress, stream, is_complete, run_one) -> list[StabilityPoint]:
    """One study on one backend, in order of the factor, stopping at the first that breaks."""
    points = []
    broken = False
    for factor, run in study:
        if isinstance(run, Exception):
            points.append(StabilityPoint(st.label, backend.name, "-", factor, "refused", str(run).split(": ")[-1],
                                         math.nan, -1, st.error_metric, math.nan, math.nan, ""))
            broken = True
            continue
        if broken:
            points.append(StabilityPoint(st.label, backend.name, run.run_id, factor, "not run", "", math.nan,
                                         -1, st.error_metric, math.nan, math.nan, ""))
            continue
        path = planned_path_for(run, backend.name, runs_dir)
        if path is not None and path.exists() and is_complete(path):
            res_path = path
        else:
            res = run_one(run, backend.name, out_dir=runs_dir, progress=progress)
            res_path = res.path
        p = _point(st, backend.name, factor, res_path)
        points.append(p)
        if stream is not None:
            print(f"  {st.label} on {backend.name}, dt x {factor:g}: {p.status}"
                  + (f" ({p.criterion} at t = {p.time_s:.4g} s)" if p.criterion else
                     f", {p.error_metric} = {p.error:.4g}, {p.wall_time_s:.1f} s"), file=stream, flush=True)
        broken = p.status not in RAN
    return points


def planned_path_for(run, backend_name: str, runs_dir: Path):
    from .matrix import MatrixPoint
    from .distributed_runs import planned_path
    try:
        return planned_path(MatrixPoint(run, backend_name), runs_dir)
    except Exception:  # noqa: BLE001 -- no reuse then
        return None


def _point(st: Study, backend: str, factor: float, path: Path) -> StabilityPoint:
    import xarray as xr

    with xr.open_dataset(path) as ds:
        a = ds.attrs
        metric = st.error_metric
        err = float(ds[metric]) if metric and metric in ds else math.nan
        return StabilityPoint(st.label, backend, str(a["run_id"]), factor, str(a["status"]),
                              str(a.get("blowup_criterion", "")), float(a.get("blowup_time_s", math.nan)),
                              int(a.get("blowup_step", -1)), metric, err, float(a["wall_time_s"]), str(path),
                              str(a.get("info_dt_criteria_broken", "")))


def stability_map(points: list[StabilityPoint]) -> list[dict]:
    """One row per (case, backend): the largest factor that ran (all smaller ones ran too),
    what broke first, and the cheapest run whose error is within 10 % of the nominal's."""
    rows = []
    for key in sorted({(p.case, p.backend) for p in points}):
        ps = sorted((p for p in points if (p.case, p.backend) == key), key=lambda p: p.factor)
        stable = [p for p in ps if p.status in RAN]
        largest = 0.0
        for p in ps:
            if p.status not in RAN:
                break
            largest = p.factor
        first_broken = next((p for p in ps if p.status not in (*RAN, "not run")), None)
        nominal = next((p for p in ps if p.factor == 1.0 and p.status == "ok"), None)
        cheap = None
        if nominal is not None and math.isfinite(nominal.error):
            ok = [p for p in stable if math.isfinite(p.error) and abs(p.error) <= 1.1 * abs(nominal.error) + 1e-12]
            cheap = min(ok, key=lambda p: p.wall_time_s) if ok else None
        rows.append({
            "case": key[0], "backend": key[1], "factors": ", ".join(f"{p.factor:g}" for p in ps),
            "largest_stable_dt_over_nominal": largest,
            "broke_first": ("nothing" if first_broken is None else
                            f"x{first_broken.factor:g}: not run, the case refuses it ({first_broken.criterion})"
                            if first_broken.status == "refused" else
                            f"x{first_broken.factor:g}: {first_broken.criterion or first_broken.status} at "
                            f"t = {first_broken.time_s:.4g} s (step {first_broken.step})"),
            "error_metric": ps[0].error_metric,
            "error_by_factor": ", ".join(f"x{p.factor:g}: {p.error:.3g}" for p in stable),
            "wall_time_by_factor_s": ", ".join(f"x{p.factor:g}: {p.wall_time_s:.1f}" for p in stable),
            "cheapest_within_10pct_of_nominal": f"x{cheap.factor:g} ({cheap.wall_time_s:.1f} s)" if cheap else "-",
        })
    return rows


def write_report(points: list[StabilityPoint], out_dir: Path = STABILITY_DIR) -> Path:
    """summary.md (the map and every point), summary.csv and dt_sweep.png under ``out_dir``."""
    import csv

    import matplotlib.pyplot as plt

    from .plots import save

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = stability_map(points)
    with open(out_dir / "summary.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(StabilityPoint.__dataclass_fields__))
        w.writeheader()
        for p in points:
            w.writerow(p.__dict__)
    cases = sorted({p.case for p in points})
    fig, axes = plt.subplots(2, max(len(cases), 1), figsize=(4.2 * max(len(cases), 1), 6.4), squeeze=False)
    for j, name in enumerate(cases):
        for backend in sorted({p.backend for p in points if p.case == name}):
            ps = sorted((p for p in points if p.case == name and p.backend == backend), key=lambda p: p.factor)
            ok = [p for p in ps if p.status in RAN]
            broke = [p for p in ps if p.status not in (*RAN, "not run", "refused")]
            line, = axes[0, j].plot([p.factor for p in ok], [abs(p.error) for p in ok], "o-", label=backend)
            axes[1, j].plot([p.factor for p in ok], [p.wall_time_s for p in ok], "o-", color=line.get_color())
            for p in broke:
                axes[0, j].axvline(p.factor, color=line.get_color(), ls=":", lw=1)
                axes[0, j].annotate(f"{p.criterion or p.status}", (p.factor, 1.0), xycoords=("data", "axes fraction"),
                                    rotation=90, va="top", ha="right", fontsize=7, color=line.get_color())
        metric = next((p.error_metric for p in points if p.case == name), "")
        axes[0, j].set_title(name, fontsize=10)
        axes[0, j].set_ylabel(f"|{metric}|", fontsize=8)
        axes[1, j].set_ylabel("wall time [s]", fontsize=8)
        axes[1, j].set_xlabel("dt / nominal dt", fontsize=8)
        for ax in axes[:, j]:
            ax.set_xscale("log", base=2)
            if any(y > 0 for line in ax.get_lines() if line.get_marker() == "o" for y in line.get_ydata()):
                ax.set_yscale("log")
            else:                    # nothing ran stably (the seed read literally, say)
                ax.text(0.5, 0.5, "no stable run", transform=ax.transAxes, ha="center", fontsize=8)
            ax.grid(alpha=0.3)
        axes[0, j].legend(fontsize=7)
    fig.suptitle("stability: error and wall time against the time step (dotted: the first dt that broke)", fontsize=10)
    save(fig, out_dir / "dt_sweep.png")
    lines = ["# Stability: the time-step sweeps", "",
             "Each case declaring `[benchmark] stability_dt_factors` runs at its nominal dt times each factor "
             "(`sphbench stability`); after the first factor that breaks, the larger ones are not run. "
             "wcsph-numba's step adapts to its own limits, so for it the case's dt is only a cap.", "",
             "![dt sweep](dt_sweep.png)", "", "## The map", "",
             "| case | backend | largest stable dt / nominal | broke first | error at each stable dt | wall time [s] | "
             "cheapest run within 10 % of the nominal's error |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['case']} | {r['backend']} | {r['largest_stable_dt_over_nominal']:g} | {r['broke_first']} | "
                     f"{r['error_metric']}: {r['error_by_factor']} | {r['wall_time_by_factor_s']} | "
                     f"{r['cheapest_within_10pct_of_nominal']} |")
    lines += ["", "A case name `CASE:VARIANT` is a hard variant of the case (`[benchmark.stability_variants]` in its "
              "file: the case with a few overrides).", "",
              "## Every point", "", "*dt limits exceeded*: the backend's own named stability limits (advective CFL, "
              "viscous, force, capillary) that the run's dt was larger than, with their values.", "",
              "| case | backend | dt / nominal | status | broke on | at t [s] | step | "
              "error | wall time [s] | dt limits exceeded |", "|---|---|---|---|---|---|---|---|---|---|"]
    for p in sorted(points, key=lambda p: (p.case, p.backend, p.factor)):
        lines.append(f"| {p.case} | {p.backend} | {p.factor:g} | {p.status} | {p.criterion or '-'} | "
                     f"{p.time_s:.4g} | {p.step} | {p.error:.4g} | {p.wall_time_s:.1f} | {p.dt_limits_broken or '-'} |")
    path = out_dir / "summary.md"
    path.write_text("\n".join(lines) + "\n")
    (out_dir / "stability.json").write_text(json.dumps(rows, indent=1))
    return path
