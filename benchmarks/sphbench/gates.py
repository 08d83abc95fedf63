"""Regression gates: the latest result of every matrix point against the case's gates
and against committed baselines (``benchmarks/baselines.toml``).

For each matrix point (case, run, backend) the newest result file under the
runs folder is taken, whatever revision made it, made with no override from the
point's own resolved case (:mod:`sphbench.results`).
Each checked metric -- every ``[[gates]]`` metric of the case and its primary
metric -- gets a verdict:

* ``GATE FAIL``   the value breaks the case's own bound (``max``/``min``);
* ``REGRESSION``  it moved the wrong way from its baseline by more than the
  tolerance: ``|now - baseline| > max(relative * |baseline|, absolute)``,
  "the wrong way" being up for a metric with a ``max`` gate or the primary
  (error) metric, down for one with only a ``min`` gate, and away from zero
  for a signed error gated from both sides (``|now| - |baseline|``);
* ``improved``    it moved the right way by more than the tolerance (bless it);
* ``ok``          within the tolerance; ``new``: no baseline yet.

A point with no result is ``MISSING``; a run that did not finish (blew up,
failed) is ``RUN <status>``.  Any of the upper-case verdicts fails the gate
(``sphbench gate`` exits 4).  ``sphbench gate --bless`` writes the latest
values of the points' checked metrics as their baselines (other points'
baselines are kept): do it when a change of results is understood and wanted
(a solver fix, a new case, a new resolution), in the same commit as the change.
"""
from __future__ import annotations

import datetime as _dt
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from .matrix import MatrixPoint
from .provenance import REPO
from .results import ResultFile, latest
from .runner import evaluate_gates, gate_applies

BASELINES = REPO / "benchmarks" / "baselines.toml"
#: Why 10 %: the isph-numba results are bit-identical run to run and across thread counts
#: (measured: 1 and 2 numba threads give the same metrics to the last digit), so any change
#: comes from the code; 10 % lets through the small shifts of a harmless change (a reordered
#: sum, a different compiler) and catches the ones that matter (a doubled dt moves the
#: hydrostatic pressure error 14-fold).  The absolute floor keeps a zero baseline usable.
DEFAULT_TOLERANCE = {"relative": 0.10, "absolute": 1e-9}
FAILING = ("GATE FAIL", "REGRESSION", "MISSING")


@dataclass
class Check:
    case: str
    run_id: str
    backend: str
    metric: str
    baseline: float
    now: float
    verdict: str
    why: str = ""

    @property
    def change(self) -> str:
        if not (math.isfinite(self.baseline) and math.isfinite(self.now)):
            return ""
        if self.baseline == 0:
            return f"{self.now - self.baseline:+.3g}"
        return f"{100 * (self.now - self.baseline) / abs(self.baseline):+.1f} %"

    @property
    def failed(self) -> bool:
        return self.verdict in FAILING or self.verdict.startswith("RUN ")


# ---------------------------------------------------------------- the baselines file

def load_baselines(path: Path = BASELINES) -> tuple[dict, dict[tuple, dict]]:
    """(tolerance, {(case, run_id, backend): {"metrics": {...}, ...}})."""
    path = Path(path)
    if not path.is_file():
        return dict(DEFAULT_TOLERANCE), {}
    try:
        raw = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: not valid TOML: {exc}") from None
    tol = dict(DEFAULT_TOLERANCE, **raw.get("tolerance", {}))
    points = {}
    for i, p in enumerate(raw.get("point", [])):
        missing = [k for k in ("case", "run", "backend", "metrics") if k not in p]
        if missing:
            raise ValueError(f"{path}: [[point]] #{i + 1}: missing {', '.join(missing)}")
        points[(p["case"], p["run"], p["backend"])] = p
    return tol, points


def _toml_str(s: str) -> str:
    return '"' + str(s).replace("\\", "\\\\").replace('"', '\\"') + '"'


def write_baselines(tolerance: dict, points: dict[tuple, dict], path: Path = BASELINES) -> Path:
    lines = ["# Baselines of `sphbench gate`: metric values per case, run and backend.",
             "# Written by `sphbench gate --bless` from the latest results; edit the tolerance by hand only",
             "# (see sphbench/gates.py for what it means).", "",
             "[tolerance]", f"relative = {tolerance['relative']!r}", f"absolute = {tolerance['absolute']!r}"]
    for key in sorted(points):
        p = points[key]
        lines += ["", "[[point]]"]
        for k in ("case", "run", "backend", "revision", "result", "blessed_utc"):
            if k in p:
                lines.append(f"{k} = {_toml_str(p[k])}")
        lines.append("[point.metrics]")
        lines += [f"{m} = {float(v)!r}" for m, v in sorted(p["metrics"].items())]
    path = Path(path)
    tmp = path.with_suffix(".toml.tmp")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(path)
    return path


# ---------------------------------------------------------------- checking

def checked_metrics(case, run=None) -> dict[str, str]:
    """metric -> the direction that is worse: "up", "down", or "away" (a signed error bounded
    from both sides, such as a pressure jump's relative error: worse is farther from zero);
    with ``run``, only the gates that apply to it (``runner.gate_applies``)."""
    sides: dict[str, set] = {}
    for g in case.gates:
        if not gate_applies(g, run):
            continue
        sides.setdefault(g["metric"], set()).update(k for k in ("max", "min") if k in g)
    out = {m: "away" if s == {"max", "min"} else "up" if "max" in s else "down" for m, s in sides.items()}
    limited = [g for g in case.gates if g["metric"] == case.primary_metric and "where" in g]
    if case.primary_metric and not (limited and not any(gate_applies(g, run) for g in limited)):
        out.setdefault(case.primary_metric, "up")     # (not where its gates say it does not exist)
    return out


def _worsening(worse: str, baseline: float, now: float) -> float:
    """How much worse ``now`` is than ``baseline`` (negative: better)."""
    if worse == "away":
        return abs(now) - abs(baseline)
    return (now - baseline) if worse == "up" else (baseline - now)


def _latest_for(points: list[MatrixPoint], runs_dir: Path) -> dict[tuple, ResultFile]:
    """(case, run_id, backend) -> the newest result of each point made from the point's own
    resolved case (a doctored copy with the same case name does not count)."""
    found = {}
    for case in {p.case for p in points}:
        resolved = {p.run.run_id: p.run.resolved() for p in points if p.case == case}
        found.update({(case, *k): v for k, v in latest(runs_dir, case, resolved=resolved).items()})
    return found


def check(points: list[MatrixPoint], runs_dir: Path, baselines: Path = BASELINES) -> list[Check]:
    tol, base = load_baselines(baselines)
    found = _latest_for(points, runs_dir)
    out: list[Check] = []
    for p in points:
        key = (p.case, p.run.run_id, p.backend)
        res = found.get(key)
        if res is None:
            out.append(Check(*key, "-", math.nan, math.nan, "MISSING", "no result: run `sphbench bench`"))
            continue
        if res.status != "ok":
            out.append(Check(*key, "-", math.nan, math.nan, f"RUN {res.status.upper()}", str(res.path)))
            continue
        bounds = {g["metric"]: g for g in evaluate_gates(p.run.case, res.metrics, p.run)}
        reference = base.get(key, {}).get("metrics", {})
        for metric, worse in checked_metrics(p.run.case, p.run).items():
            now = res.metrics.get(metric, math.nan)
            b = float(reference.get(metric, math.nan))
            g = bounds.get(metric)
            if g is not None and not g["passed"]:
                bound = " and ".join(x for x in (f">= {g['min']:g}" if g["min"] is not None else "",
                                                 f"<= {g['max']:g}" if g["max"] is not None else "") if x)
                out.append(Check(*key, metric, b, now, "GATE FAIL", f"must be {bound}: {g['why']}"))
                continue
            if not math.isfinite(b):
                out.append(Check(*key, metric, b, now, "new", "no baseline: `sphbench gate --bless`"))
                continue
            delta = _worsening(worse, b, now)
            band = max(tol["relative"] * abs(b), tol["absolute"])
            if not math.isfinite(now) or delta > band:
                verdict = "REGRESSION"
            elif -delta > band:
                verdict = "improved"
            else:
                verdict = "ok"
            out.append(Check(*key, metric, b, now, verdict, f"tolerance {tol['relative']:g} relative"))
    return out


def bless(points: list[MatrixPoint], runs_dir: Path, baselines: Path = BASELINES,
          allow_dirty: bool = False) -> tuple[list[str], int]:
    """Write the latest results of ``points`` as their baselines; returns what was done per point
    and how many points were refused.  A result made by an uncommitted tree (revision
    ``<rev>+dirty``) is refused unless ``allow_dirty``: a baseline must be reproducible from
    a commit."""
    tol, base = load_baselines(baselines)
    found = _latest_for(points, runs_dir)
    now = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    said, refused = [], 0
    for p in points:
        key = (p.case, p.run.run_id, p.backend)
        res = found.get(key)
        if res is None or res.status != "ok":
            said.append(f"{p.label}: not blessed ({'no result' if res is None else 'status ' + res.status})")
            continue
        if res.revision.endswith("+dirty") and not allow_dirty:
            refused += 1
            said.append(f"{p.label}: not blessed: {res.path.name} was made by an uncommitted tree "
                        f"(revision {res.revision}); commit, run it again, then bless")
            continue
        metrics = {m: res.metrics[m] for m in checked_metrics(p.run.case, p.run) if m in res.metrics}
        try:
            rel = str(res.path.resolve().relative_to(REPO))
        except ValueError:
            rel = str(res.path)
        base[key] = {"case": p.case, "run": p.run.run_id, "backend": p.backend, "revision": res.revision,
                     "result": rel, "blessed_utc": now, "metrics": metrics}
        said.append(f"{p.label}: blessed {len(metrics)} metrics from {res.path.name} (revision {res.revision[:12]})")
    write_baselines(tol, base, baselines)
    return said, refused


def table(checks: list[Check]) -> str:
    """The readable table ``sphbench gate`` prints."""
    head = ("case", "backend", "run", "metric", "baseline", "now", "change", "verdict")
    rows = [(c.case, c.backend, c.run_id.split("[", 1)[-1].rstrip("]") if "[" in c.run_id else "-", c.metric,
             f"{c.baseline:.4g}" if math.isfinite(c.baseline) else "-",
             f"{c.now:.4g}" if math.isfinite(c.now) else "-", c.change or "-",
             c.verdict + (f" ({c.why})" if c.failed and c.why else "")) for c in checks]
    widths = [max(len(str(r[i])) for r in [head, *rows]) for i in range(len(head) - 1)]
    fmt = "  ".join(f"{{:{w}}}" for w in widths) + "  {}"
    return "\n".join([fmt.format(*head), fmt.format(*("-" * w for w in widths), "-------"),
                      *(fmt.format(*r) for r in rows)])
