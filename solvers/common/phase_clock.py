"""Where a run's wall time goes: seconds per phase, for the run's ``info``.

A backend times its Python-side phases with ``with clock.phase(name):`` and adds
the phases its compiled loop timed itself (nanoseconds summed with
``common.clock.now_ns``) with :meth:`PhaseClock.add_compiled`.  ``compilation``
is a phase of its own that is not part of the run's wall time: a backend compiles
(or loads from numba's cache) before it starts the clock of the run.
"""
from __future__ import annotations

import time
from contextlib import contextmanager

COMPILATION = "compilation"


class PhaseClock:
    def __init__(self):
        self.seconds: dict[str, float] = {}

    @contextmanager
    def phase(self, name: str):
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - t0

    def add_compiled(self, names, phase_ns) -> None:
        for name, ns in zip(names, phase_ns):
            self.seconds[name] = self.seconds.get(name, 0.0) + float(ns) * 1e-9

    def info(self, wall_time: float) -> dict[str, float]:
        """``phase_<name>_s`` for every phase, ``phase_other_s`` for the rest of ``wall_time``
        (the run without compilation) and ``compile_time_s``."""
        run = {k: v for k, v in self.seconds.items() if k != COMPILATION}
        out = {f"phase_{k}_s": v for k, v in run.items()}
        out["phase_other_s"] = max(wall_time - sum(run.values()), 0.0)
        out["compile_time_s"] = self.seconds.get(COMPILATION, 0.0)
        return out
