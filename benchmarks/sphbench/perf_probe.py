"""One measurement of ``sphbench perf``, in a process of its own: run a case on a
backend with a given number of numba threads and print what it cost as one JSON line.

    python perf_probe.py '{"case": "dam_break", "sweep": {"resolution": 20}, ...}' [--tree DIR]

``--tree DIR`` imports sphbench from another checkout (a git worktree of the revision
being compared), so that two revisions run the same measurement from the same probe;
only interfaces every revision has are used (``load_case``, ``build_scene``, a
backend's ``run`` and its ``info``).  A process of its own gives each measurement a
clean peak RSS, its own numba thread count and, for the start-up measurement, its own
numba cache.
"""
from __future__ import annotations

import importlib.abc
import importlib.util
import json
import os
import resource
import sys
import time
from pathlib import Path

T_PROCESS = time.perf_counter()


class _TreeFinder(importlib.abc.MetaPathFinder):
    """Finds sphbench's three package roots in another checkout (the layout of pyproject.toml)."""

    def __init__(self, tree: Path):
        self.roots = {"sphbench": tree / "benchmarks" / "sphbench", "sphbench.solvers": tree / "solvers",
                      "sphbench.reference_data": tree / "reference_data"}

    def find_spec(self, name, path=None, target=None):
        root = self.roots.get(name)
        if root is None:
            return None
        return importlib.util.spec_from_file_location(name, root / "__init__.py",
                                                      submodule_search_locations=[str(root)])


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _scene(spec: dict, sweep: dict):
    from sphbench.cases import load_case
    from sphbench.scene_builder import build_scene

    case = load_case(spec["case"], spec.get("sets", []))
    run = case.runs(sweep)[0]
    options = dict(case.backend_options.get(spec["backend"], {}))
    scene = build_scene(run, options)
    steps = spec.get("steps")
    if steps:     # a fixed number of the case's steps: frames at the start and the end only
        import numpy as np

        end = float(steps) * float(scene.numerics["dt"])
        scene.output_times = np.array([0.0, end])
        scene.end_time = end
    return scene


def first_interval(scene):
    """The scene over its first output interval only (a warm-up that compiles every path)."""
    import numpy as np

    scene.output_times = np.asarray(scene.output_times)[:2]
    scene.end_time = float(scene.output_times[-1])
    return scene


def measure(spec: dict) -> dict:
    from sphbench.solvers import registry

    backend = registry.get(spec["backend"])
    # warm-up: compile (or load from the cache) on a small scene of the same case
    t0 = time.perf_counter()
    backend.run(first_interval(_scene(spec, spec.get("warmup_sweep", spec.get("sweep", {})))))
    warmup = time.perf_counter() - t0
    startup = time.perf_counter() - T_PROCESS
    rss0 = _rss_mb()
    scene = _scene(spec, spec.get("sweep", {}))
    t0 = time.perf_counter()
    out = backend.run(scene)
    wall = time.perf_counter() - t0
    info = out.info
    solver = float(info.get("solver_wall_time_s", wall))
    steps = int(info.get("steps", len(out.step_times)))
    n = int(scene.n_particles)
    nf = int(scene.n_fluid)
    import numba

    return {
        "spec": spec, "backend_version": getattr(backend, "version", "?"),
        "threads": int(numba.get_num_threads()), "particles": n, "fluid": nf, "steps": steps,
        "solver_s": solver, "run_s": wall, "warmup_s": warmup, "startup_s": startup,
        "compile_s": float(info.get("compile_time_s", float("nan"))),
        "particle_steps_per_s": n * steps / solver, "fluid_particle_steps_per_s": nf * steps / solver,
        "ns_per_fluid_particle_step": 1e9 * solver / (nf * steps) if nf * steps else float("nan"),
        "rss_baseline_mb": rss0, "rss_peak_mb": _rss_mb(),
        "bytes_per_particle": (_rss_mb() - rss0) * 1024 * 1024 / n,
        "mean_correction_iterations": info.get("mean_correction_iterations"),
        "phases": {k[len("phase_"):-2]: v for k, v in info.items() if k.startswith("phase_") and k.endswith("_s")},
    }


def main(argv: list[str]) -> int:
    spec = json.loads(argv[0])
    if "--tree" in argv:
        sys.meta_path.insert(0, _TreeFinder(Path(argv[argv.index("--tree") + 1]).resolve()))
    if spec.get("threads"):
        os.environ["NUMBA_NUM_THREADS"] = str(spec["threads"])
    print("PERF " + json.dumps(measure(spec)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
