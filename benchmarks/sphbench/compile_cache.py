"""``sphbench compile``: fill numba's on-disk cache for every case on the built-in numba
backends, one process per loop family, all cores at once.

A numba backend compiles a step loop for each combination of physics a scene asks for
(with or without the capillary force, with or without heat conduction ...); numba compiles
on one core.  On an empty cache the tests and the matrix would compile them one after the
other (and two matrix workers the same loop twice, at the same time); compiling every
family first, in parallel processes, uses every core for it, and then every later process
loads the loops from the cache (``~/.cache/sphbench/numba/<source hash>``).

A family is a backend and the set of physics modules of a case's scene; each is compiled by
running the coarsest point of one such case over its first output interval.  Families that
share a compiled piece (``Backend.compiled_parts``: isph-numba's capillary step loop serves
the slope, the drops and the freezing slope) are not started together: the second waits
for the first and then loads the piece from the cache.  A warm-up is
not a test: a family that fails is reported and the others go on.
"""
from __future__ import annotations

import os
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from multiprocessing import get_context

from sphbench.solvers.interface import contract


#: the backends whose loops numba compiles (external backends cache their own code)
NUMBA_BACKENDS = ("isph-numba", "wcsph-numba")


def _coarsest(case):
    return max(case.runs(), key=lambda r: float(r.numerics["spacing"]))     # the largest spacing


def families(case_names: list[str], backends: list[str]) -> list[tuple[str, str, str, frozenset]]:
    """(backend, case, physics label, compiled parts) for each backend and distinct physics
    set (the parts: ``Backend.compiled_parts``), the families with the most parts first."""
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
                parts = frozenset(contract(backend, "compiled_parts")(scene))
                out.append((name, case_name, "+".join(sorted(scene.physics)), parts))
    return sorted(out, key=lambda f: (-len(f[3]), -len(f[2].split("+"))))


def _next(waiting: list, compiling: set, done: set):
    """The waiting family to start now: none of its parts being compiled elsewhere, the most
    parts not compiled yet (None if every waiting family shares a part with a running one)."""
    free = [f for f in waiting if not (f[3] & compiling)]
    return max(free, key=lambda f: len(f[3] - done), default=None)


def _compile_one(backend_name: str, case_name: str) -> tuple[float, float, str]:
    """In a worker process: run the case's coarsest point over its first output interval.
    Returns (seconds, the run's compile_time_s, '' or what went wrong)."""
    t0 = time.perf_counter()
    try:
        from sphbench.solvers import registry

        from .cases import load_case
        from .perf_probe import first_interval
        from .scene_builder import build_scene

        case = load_case(case_name)
        out = registry.get(backend_name).run(first_interval(build_scene(_coarsest(case),
                                                                dict(case.backend_options.get(backend_name, {})))))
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
        + ", ".join(f"{b} [{p}]" for b, _, p, _ in fams))
    t0 = time.perf_counter()
    failed = 0
    saved = os.environ.get("NUMBA_NUM_THREADS")
    os.environ["NUMBA_NUM_THREADS"] = "1"         # the processes compile; one thread each runs the few steps
    try:
        with ProcessPoolExecutor(max_workers=n, mp_context=get_context("spawn")) as pool:
            waiting, running, compiling, done = list(fams), {}, set(), set()
            while waiting or running:
                while waiting and len(running) < n:
                    fam = _next(waiting, compiling, done)
                    if fam is None:
                        if running:
                            break             # wait for the piece it shares to be compiled
                        fam = waiting[0]
                    waiting.remove(fam)
                    compiling |= fam[3]
                    running[pool.submit(_compile_one, fam[0], fam[1])] = fam
                finished, _ = wait(running, return_when=FIRST_COMPLETED)
                for job in finished:
                    b, c, p, parts = running.pop(job)
                    compiling -= parts
                    done |= parts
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
