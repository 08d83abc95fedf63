"""Where a run's wall time goes: seconds per phase, for the run's ``info``.

A backend times its Python-side phases with ``with clock.phase(name):`` and adds
the phases its compiled loop timed itself (nanoseconds summed with
``common.clock.now_ns``) with :meth:`PhaseClock.add_compiled`.  ``compilation``
is a phase of its own that is not part of the run's wall time: a backend compiles
(or loads from numba's cache) before it starts the clock of the run.

A function first called in the set-up (the neighbour list, the kernel deficit) or in
another phase compiles there when numba's cache is empty; the clock listens to numba's
compilation events from its creation until :meth:`info`, and moves the time of every
compilation outside the ``compilation`` phase into it (out of the phase it happened in,
if any).  Without this, a run on an empty cache carried 20-25 s of set-up compilation in
its wall time (the dam break at a/dx = 20: 28.7 s against 4.2 s of stepping).
"""
from __future__ import annotations

import time
from contextlib import contextmanager

from numba.core import event

COMPILATION = "compilation"


class _CompileListener(event.Listener):
    """Top-level ``numba:compile`` events (a compilation triggers nested ones): their
    durations, handed to the clock."""

    def __init__(self, clock: "PhaseClock"):
        self.clock = clock
        self.depth = 0
        self.t0 = 0.0

    def on_start(self, ev):
        if self.depth == 0:
            self.t0 = time.perf_counter()
        self.depth += 1

    def on_end(self, ev):
        self.depth -= 1
        if self.depth == 0:
            self.clock._compiled_outside(time.perf_counter() - self.t0)


class PhaseClock:
    def __init__(self):
        self.seconds: dict[str, float] = {}
        self._open: list[str] = []
        self._listener = _CompileListener(self)
        event.register("numba:compile", self._listener)

    def _stop_listening(self) -> None:
        if self._listener is not None:
            event.unregister("numba:compile", self._listener)
            self._listener = None

    def __del__(self):
        try:
            self._stop_listening()
        except Exception:       # interpreter shutdown
            pass

    def _compiled_outside(self, seconds: float) -> None:
        if COMPILATION in self._open:
            return
        self.seconds[COMPILATION] = self.seconds.get(COMPILATION, 0.0) + seconds
        if self._open:          # taken out of the phase it happened in (added when that phase ends)
            self.seconds[self._open[-1]] = self.seconds.get(self._open[-1], 0.0) - seconds

    @contextmanager
    def phase(self, name: str):
        t0 = time.perf_counter()
        self._open.append(name)
        try:
            yield
        finally:
            self._open.pop()
            self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - t0

    def add_compiled(self, names, phase_ns) -> None:
        for name, ns in zip(names, phase_ns):
            self.seconds[name] = self.seconds.get(name, 0.0) + float(ns) * 1e-9

    def info(self, wall_time: float) -> dict[str, float]:
        """``phase_<name>_s`` for every phase, ``phase_other_s`` for the rest of ``wall_time``
        (the run without compilation) and ``compile_time_s`` (stops listening to numba)."""
        self._stop_listening()
        run = {k: v for k, v in self.seconds.items() if k != COMPILATION}
        out = {f"phase_{k}_s": v for k, v in run.items()}
        out["phase_other_s"] = max(wall_time - sum(run.values()), 0.0)
        out["compile_time_s"] = self.seconds.get(COMPILATION, 0.0)
        return out
