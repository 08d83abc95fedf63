"""``sphbench compile``: fill numba's on-disk cache for every case on the built-in numba
backends, one process per loop family, all cores at once.

A numba backend compiles a step loop for each combination of physics a scene asks for
(with or without the capillary force, with or without heat conduction ...); numba compiles
on one core.  On an empty cache the tests and the matrix would compile them one after the
other (and two matrix workers the same loop twice, at the same time); compiling every
family first, in parallel processes, uses every core for it, and then every later process
loads the loops from the cache (``~/.cache/sphbench/numba/<source hash>``).

A family is a backend and the set of physics modules of a case's scene; each is compiled by
running the coarsest point of one such case over its first output interval.  A warm-up is
not a test: a family that fails is reported and the others go on.
"""
from __future__ import annotations

import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context

#: the backends whose loops numba compiles (external backends cache their own code)
NUMBA_BACKENDS = ("isph-numba", "wcsph-numba")


def _coarsest(case):
    return max(case.runs(), key=lambda r: float(r.numerics["spacing"]))     # the largest spacing


def families(case_names: list[str], backends: list[str]) -> list[tuple[str, str, str]]:
    """(backend, case, physics label) for each backend and distinct physics set, the
    richest physics first (its loop takes longest to compile)."""
    from .cases import load_case
    from .scene_builder import build_scene
    from sphbench.solvers.interface import BackendError, check_supported
    from sphbench.solvers import registry

    seen, out = set(), []
    for name in backends:
        try:
            backend = registry.get(name)
        except BackendError:
            continue
        for case_name in case_names:
            case = load_case(case_name)
            scene = build_scene(_coarsest(case), dict(case.backend_options.get(name, {})))
            try:
                check_supported(backend, scene)
            except BackendError:
                continue
            key = (name, frozenset(scene.physics))
            if key not in seen:
                seen.add(key)
                out.append((name, case_name, "+".join(sorted(scene.physics))))
    return sorted(out, key=lambda f: -len(f[2].split("+")))


def _compile_one(backend_name: str, case_name: str) -> tuple[float, float, str]:
    """In a worker process: run the case's coarsest point over its first output interval.
    Returns (seconds, the run's compile_time_s, '' or what went wrong)."""
    t0 = time.perf_counter()
    try:
        import numpy as np

        from sphbench.solvers import registry

        from .cases import load_case
        from .scene_builder import build_scene

        case = load_case(case_name)
        scene = build_scene(_coarsest(case), dict(case.backend_options.get(backend_name, {})))
        scene.output_times = np.asarray(scene.output_times)[:2]
        scene.end_time = float(scene.output_times[-1])
        out = registry.get(backend_name).run(scene)
        return time.perf_counter() - t0, float(out.info.get("compile_time_s", float("nan"))), ""
    except Exception as exc:      # noqa: BLE001 -- a warm-up: say what failed, let the others go on
        return time.perf_counter() - t0, float("nan"), f"{type(exc).__name__}: {str(exc).splitlines()[0][:200]}"


def compile_all(case_names: list[str], backends: list[str] | None = None, processes: int | None = None,
                say=print) -> int:
    """Compile every family in ``processes`` processes (default: the cores).  Returns the
    number of families that failed."""
    fams = families(case_names, list(backends or NUMBA_BACKENDS))
    if not fams:
        say("compile: no numba backend family to compile")
        return 0
    n = max(1, min(processes or os.cpu_count() or 1, len(fams)))
    say(f"compile: {len(fams)} loop families on {n} process(es): "
        + ", ".join(f"{b} [{p}]" for b, _, p in fams))
    t0 = time.perf_counter()
    failed = 0
    saved = os.environ.get("NUMBA_NUM_THREADS")
    os.environ["NUMBA_NUM_THREADS"] = "1"         # the processes compile; one thread each runs the few steps
    try:
        with ProcessPoolExecutor(max_workers=n, mp_context=get_context("spawn")) as pool:
            jobs = {pool.submit(_compile_one, b, c): (b, c, p) for b, c, p in fams}
            for job in as_completed(jobs):
                b, c, p = jobs[job]
                seconds, compiled, error = job.result()
                if error:
                    failed += 1
                    say(f"  {b} [{p}] ({c}): FAILED after {seconds:.1f} s: {error}")
                else:
                    say(f"  {b} [{p}] ({c}): {seconds:.1f} s, of which compilation {compiled:.1f} s")
    finally:
        if saved is None:
            os.environ.pop("NUMBA_NUM_THREADS", None)
        else:
            os.environ["NUMBA_NUM_THREADS"] = saved
    say(f"compile: done in {time.perf_counter() - t0:.1f} s" + (f", {failed} failed" if failed else ""))
    return failed
