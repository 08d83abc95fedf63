"""``sphbench perf``: how fast the built-in backends are, measured on fixed scenes.

Every figure comes from a process of its own (``perf_probe.py``: clean peak RSS,
its own numba thread count), after a warm-up on a small scene of the same case, so
compilation is never in a timed figure; each is the median of ``--repeats`` runs.

* **throughput**: the dam break at a/dx = 20 (2,592 particles, 800 fluid) per backend
  on 1 and 2 threads: solver wall time, particle-steps per second (all particles,
  and fluid only), the speed-up from 1 to 2 threads;
* **scaling**: hydrostatic tanks of about 1e4, 1e5 and 1e6 fluid particles, about 200
  time steps (200 of the case's dt for isph-numba, 60 for wcsph-numba, whose adaptive
  step is about a third of it), 2 threads: the cost per fluid particle-step and the
  memory per particle (peak RSS over the RSS after the warm-up, divided by the particles);
  the 1e5 tank also on one thread (the speed-up of the second core on a large scene);
* **start-up**: a tiny run with an empty numba cache (cold: compilation included)
  and with the cache filled (cached): process wall time, and compilation alone;
* **cases**: the wall time of the dam break at a/dx = 40, the seed's slope at
  19.5 degrees at d = 0.5 mm to 2.5 s, and the hydrostatic tank at 40 (isph-numba,
  2 threads).

``--against REV`` measures the same probes on another revision in the same session
(a temporary git worktree, imported by the same probe), alternating the two, and
prints the ratio of each figure pair by pair: a comparison of revisions that holds
when the machine's speed drifts.  Figures go to ``reports/perf/perf.md`` and
``perf.json``; every run appends a row to ``reports/perf/history.csv`` (the speed
history over commits).  Speed is measured here, never in a timed test.
"""
from __future__ import annotations

import csv
import datetime as _dt
import json
import os
import subprocess
import sys
import tempfile
from contextlib import contextmanager
from pathlib import Path

from .provenance import REPO, environment, git_revision

PROBE = Path(__file__).with_name("perf_probe.py")
OUT = REPO / "reports" / "perf"

#: fluid particles of the scaling tanks -> the hydrostatic case's resolution (2 R^2 fluid)
SCALING = {1e4: 71, 1e5: 224, 1e6: 707}


def probes(quick: bool, max_fluid: float = 1e6) -> list[tuple[str, dict]]:
    """(label, probe spec) of every measurement."""
    out = []
    for backend in ("isph-numba", "wcsph-numba"):
        for threads in (1, 2):
            out.append((f"throughput {backend} {threads} thread{'s' if threads > 1 else ''}",
                        {"kind": "throughput", "case": "dam_break", "sweep": {"resolution": 20},
                         "warmup_sweep": {"resolution": 10}, "backend": backend, "threads": threads}))
    for target, res in SCALING.items():
        if target > (1e5 if quick else max_fluid):
            continue
        for backend, steps in (("isph-numba", 200), ("wcsph-numba", 60)):
            # (wcsph-numba's adaptive step is about a third of the case's dt: 60 of those is
            # about 200 of its own)
            out.append((f"scaling {backend} {target:.0e} fluid",
                        {"kind": "scaling", "case": "hydrostatic", "sweep": {"resolution": res},
                         "warmup_sweep": {"resolution": 10}, "backend": backend, "threads": 2, "steps": steps,
                         "target": target}))
            if target == 1e5 and not quick:
                # the same tank on one thread: the speed-up of the second core on a large scene
                out.append((f"one thread {backend} 1e+05 fluid",
                            {"kind": "scaling", "case": "hydrostatic", "sweep": {"resolution": res},
                             "warmup_sweep": {"resolution": 10}, "backend": backend, "threads": 1,
                             "steps": steps, "target": target}))
    if not quick:
        for label, case, sweep in (("dam break a/dx = 40", "dam_break", {"resolution": 40}),
                                   ("slope 19.5 deg, d = 0.5 mm", "slope", {"theta_deg": 19.5, "paper_dt": 0}),
                                   ("hydrostatic 40", "hydrostatic", {"resolution": 40})):
            warm = {"resolution": 10} if "resolution" in sweep else dict(sweep)
            out.append((f"case {label}", {"kind": "case", "case": case, "sweep": sweep, "warmup_sweep": warm,
                                          "backend": "isph-numba", "threads": 2}))
    return out


def startup_spec() -> dict:
    return {"kind": "startup", "case": "hydrostatic", "sweep": {"resolution": 10}, "warmup_sweep": {"resolution": 10},
            "backend": "isph-numba", "threads": 2, "steps": 10}


def _run_probe(spec: dict, tree: Path | None, cache: str | None = None) -> dict:
    env = dict(os.environ)
    env["NUMBA_NUM_THREADS"] = str(spec["threads"])
    if cache is not None:
        env["SPHBENCH_NUMBA_CACHE"] = cache
    cmd = [sys.executable, str(PROBE), json.dumps(spec)] + (["--tree", str(tree)] if tree else [])
    t0 = _dt.datetime.now()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=str(tree or REPO))
    elapsed = (_dt.datetime.now() - t0).total_seconds()
    for line in proc.stdout.splitlines():
        if line.startswith("PERF "):
            out = json.loads(line[5:])
            out["process_s"] = elapsed
            return out
    raise RuntimeError(f"perf probe failed ({spec['kind']} {spec['case']} {spec['backend']}): "
                       + (proc.stderr.strip().splitlines() or ["no output"])[-1])


@contextmanager
def _worktree(rev: str):
    """A detached worktree of ``rev`` in a temporary folder (removed afterwards)."""
    tmp = Path(tempfile.mkdtemp(prefix="sphbench-perf-"))
    path = tmp / "tree"
    subprocess.run(["git", "worktree", "add", "--detach", str(path), rev], cwd=REPO, check=True,
                   capture_output=True, text=True)
    try:
        yield path
    finally:
        subprocess.run(["git", "worktree", "remove", "--force", str(path)], cwd=REPO, capture_output=True)
        subprocess.run(["git", "worktree", "prune"], cwd=REPO, capture_output=True)


FIGURES = ("solver_s", "particle_steps_per_s", "fluid_particle_steps_per_s", "ns_per_fluid_particle_step",
           "bytes_per_particle")


def _median(runs: list[dict]) -> dict:
    """The run with the median solver time (its other figures with it), plus the spread."""
    ordered = sorted(runs, key=lambda r: r["solver_s"])
    mid = dict(ordered[len(ordered) // 2])
    mid["solver_s_min"], mid["solver_s_max"] = ordered[0]["solver_s"], ordered[-1]["solver_s"]
    mid["repeats"] = len(runs)
    return mid


def run_perf(quick: bool = False, repeats: int = 3, against: str | None = None, out_dir: Path = OUT,
             stream=sys.stdout, max_fluid: float = 1e6) -> dict:
    trees: list[tuple[str, Path | None]] = [("current", None)]
    ctx = _worktree(against) if against else None
    if ctx is not None:
        trees.append((against, ctx.__enter__()))
    results: dict = {"measurements": {}, "startup": {}, "revision": git_revision(), "against": against,
                     "environment": environment(), "quick": quick}
    try:
        for label, spec in probes(quick, max_fluid):
            n = 1 if (spec["kind"] == "case" or spec.get("target", 0) >= 1e6) else repeats
            runs: dict[str, list[dict]] = {name: [] for name, _ in trees}
            for _ in range(n):
                for name, tree in trees:         # alternate A, B, A, B: drift hits both
                    runs[name].append(_run_probe(spec, tree))
            results["measurements"][label] = {name: _median(r) for name, r in runs.items()}
            _print_line(label, results["measurements"][label], trees, stream)
        for name, tree in trees:
            with tempfile.TemporaryDirectory(prefix="sphbench-numba-") as cache:
                cold = _run_probe(startup_spec(), tree, cache)
                warm = _run_probe(startup_spec(), tree, cache)
            results["startup"][name] = {"cold_process_s": cold["process_s"], "cold_compile_s": cold["warmup_s"],
                                        "cached_process_s": warm["process_s"], "cached_startup_s": warm["startup_s"]}
            s = results["startup"][name]
            print(f"start-up [{name}]: cold {s['cold_process_s']:.1f} s (compilation {s['cold_compile_s']:.1f} s), "
                  f"cached {s['cached_process_s']:.1f} s", file=stream, flush=True)
    finally:
        if ctx is not None:
            ctx.__exit__(None, None, None)
    _write(results, out_dir)
    return results


def _print_line(label, by_tree, trees, stream):
    cur = by_tree["current"]
    text = (f"{label:42s} {cur['solver_s']:8.2f} s  {cur['particle_steps_per_s']:9.3g} ps/s  "
            f"{cur['fluid_particle_steps_per_s']:9.3g} fluid ps/s  {cur['ns_per_fluid_particle_step']:7.0f} ns/fluid-ps"
            + (f"  {cur['bytes_per_particle']:6.0f} B/particle" if label.startswith("scaling") else ""))
    if len(trees) > 1:
        other = by_tree[trees[1][0]]
        text += f"  | {trees[1][0][:10]}: {other['solver_s']:.2f} s, speed-up {other['solver_s'] / cur['solver_s']:.2f}x"
    print(text, file=stream, flush=True)


def _write(results: dict, out_dir: Path) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "perf.json").write_text(json.dumps(results, indent=1, default=str))
    (out_dir / "perf.md").write_text(markdown(results))
    history = out_dir / "history.csv"
    new = not history.exists()
    with history.open("a", newline="") as fh:
        w = csv.writer(fh)
        if new:
            w.writerow(["date_utc", "revision", "measurement", "solver_s", "particle_steps_per_s",
                        "ns_per_fluid_particle_step", "bytes_per_particle", "cpu"])
        for label, by_tree in results["measurements"].items():
            m = by_tree["current"]
            w.writerow([results["environment"]["created_utc"], results["revision"], label, f"{m['solver_s']:.4g}",
                        f"{m['particle_steps_per_s']:.4g}", f"{m['ns_per_fluid_particle_step']:.4g}",
                        f"{m['bytes_per_particle']:.4g}", results["environment"]["machine_cpu"]])


def markdown(results: dict) -> str:
    env = results["environment"]
    against = results.get("against")
    lines = [f"# sphbench perf ({'quick' if results.get('quick') else 'full'})", "",
             f"Revision {results['revision']}" + (f", against {against}" if against else "")
             + f"; {env['machine_cpu']}, {env['machine_cores']} cores; numba {env['numba_version']}; "
             f"{env['created_utc']}.  Medians of the repeats (solver wall time, compilation excluded).", ""]
    head = ["measurement", "particles", "fluid", "steps", "threads", "solver s", "particle-steps/s",
            "fluid particle-steps/s", "ns / fluid particle-step", "bytes / particle (scaling)", "corr. it/step"]
    if against:
        head += [f"{against} solver s", "speed-up"]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for label, by_tree in results["measurements"].items():
        m = by_tree["current"]
        it = m.get("mean_correction_iterations")
        row = [label, m["particles"], m["fluid"], m["steps"], m["threads"], f"{m['solver_s']:.2f}",
               f"{m['particle_steps_per_s']:.3g}", f"{m['fluid_particle_steps_per_s']:.3g}",
               f"{m['ns_per_fluid_particle_step']:.0f}",
               f"{m['bytes_per_particle']:.0f}" if label.startswith("scaling") else "-",
               f"{it:.2f}" if isinstance(it, (int, float)) else "-"]
        if against:
            o = by_tree[against]
            row += [f"{o['solver_s']:.2f}", f"{o['solver_s'] / m['solver_s']:.2f}x"]
        lines.append("| " + " | ".join(str(x) for x in row) + " |")
    meas = results["measurements"]
    lines += ["", "Thread speed-up (1 -> 2 threads; dam break a/dx = 20 unless said):"]
    for backend in ("isph-numba", "wcsph-numba"):
        one, two = meas.get(f"throughput {backend} 1 thread"), meas.get(f"throughput {backend} 2 threads")
        if one and two:
            lines.append(f"- {backend}: {one['current']['solver_s'] / two['current']['solver_s']:.2f}x")
    for backend in ("isph-numba", "wcsph-numba"):
        one, two = meas.get(f"one thread {backend} 1e+05 fluid"), meas.get(f"scaling {backend} 1e+05 fluid")
        if one and two:
            lines.append(f"- {backend}, tank of 1e5 fluid particles: "
                         f"{one['current']['solver_s'] / two['current']['solver_s']:.2f}x")
    scal = {k: v["current"] for k, v in meas.items() if k.startswith("scaling")}
    for backend in ("isph-numba", "wcsph-numba"):
        costs = [m["ns_per_fluid_particle_step"] for k, m in scal.items() if backend in k]
        if len(costs) > 1:
            lines.append(f"- {backend}: cost per fluid particle-step from the smallest to the largest tank "
                         f"{min(costs):.0f}-{max(costs):.0f} ns (ratio {max(costs) / min(costs):.2f})")
    lines += ["", "Start-up (a hydrostatic tank at 10 for 10 steps, in a fresh process):", ""]
    for name, s in results["startup"].items():
        lines.append(f"- {name}: empty numba cache {s['cold_process_s']:.1f} s (compilation "
                     f"{s['cold_compile_s']:.1f} s); cached {s['cached_process_s']:.1f} s")
    lines += ["", "Phases of the largest runs (seconds):", ""]
    for label, by_tree in meas.items():
        m = by_tree["current"]
        if m["solver_s"] > 5:
            lines.append(f"- {label}: " + ", ".join(f"{k} {v:.2f}" for k, v in sorted(m["phases"].items(),
                                                                                    key=lambda kv: -kv[1])))
    return "\n".join(lines) + "\n"
