"""The performance report's arithmetic (speed is measured by `sphbench perf`, never in a test)."""
from sphbench import perf


def _m(solver_s, fluid, steps, threads, particles=None):
    particles = particles or fluid
    return {"current": {"solver_s": solver_s, "particles": particles, "fluid": fluid, "steps": steps,
                        "threads": threads, "particle_steps_per_s": particles * steps / solver_s,
                        "fluid_particle_steps_per_s": fluid * steps / solver_s,
                        "ns_per_fluid_particle_step": 1e9 * solver_s / (fluid * steps),
                        "bytes_per_particle": 600.0, "phases": {"correction": solver_s / 2}}}


def test_markdown_speed_ups_and_flatness():
    meas = {"throughput isph-numba 1 thread": _m(3.0, 800, 1890, 1),
            "throughput isph-numba 2 threads": _m(2.0, 800, 1890, 2),
            "scaling isph-numba 1e+04 fluid": _m(1.2, 10_000, 200, 2),
            "scaling isph-numba 1e+05 fluid": _m(15.0, 100_000, 200, 2),
            "one thread isph-numba 1e+05 fluid": _m(24.0, 100_000, 200, 1)}
    env = {"machine_cpu": "cpu", "machine_cores": 2, "numba_version": "0", "created_utc": "now"}
    text = perf.markdown({"measurements": meas, "startup": {}, "revision": "r", "environment": env})
    assert "- isph-numba: 1.50x" in text                               # 3.0 s / 2.0 s
    assert "- isph-numba, tank of 1e5 fluid particles: 1.60x" in text  # 24 s / 15 s
    # 600 ns and 750 ns per fluid particle-step: the one-thread tank is not a scaling point
    assert "600-750 ns (ratio 1.25)" in text


def test_the_one_thread_tank_is_in_the_full_set_only():
    full = [label for label, _ in perf.probes(False, 1e5)]
    quick = [label for label, _ in perf.probes(True)]
    assert "one thread isph-numba 1e+05 fluid" in full and "one thread wcsph-numba 1e+05 fluid" in full
    assert not any(label.startswith("one thread") for label in quick)
    assert not any("1e+06" in label for label in full)                 # --max-fluid 1e5
