"""The phase clock moves numba compilations that happen outside the compilation phase (a
function first called in the set-up, on an empty cache) into it, out of the run's wall time."""
import time

from numba import njit

from sphbench.solvers.common.phase_clock import PhaseClock


def test_a_compilation_in_another_phase_is_counted_as_compilation():
    @njit                     # a fresh function: compiled at its first call, here
    def f(x):
        s = 0.0
        for i in range(x):
            s += i ** 0.5
        return s

    clock = PhaseClock()
    t0 = time.perf_counter()
    with clock.phase("output"):
        f(10)                 # compiles (tens of milliseconds at least)
        time.sleep(0.05)
    with clock.phase("compilation"):
        time.sleep(0.02)
    wall = time.perf_counter() - t0
    info = clock.info(wall)
    assert info["compile_time_s"] > 0.02 + 0.01
    assert 0.05 <= info["phase_output_s"] < 0.05 + 0.5 * (info["compile_time_s"] - 0.02)
    # after info() the clock no longer listens: a later compilation is not counted
    @njit
    def g(x):
        return x + 1

    g(1)
    assert clock.info(wall)["compile_time_s"] == info["compile_time_s"]
