"""The PySPH adapter (``pysph-wcsph``, ``pysph-sisph``): refused cleanly without its environment; a crashing or
interrupted PySPH process keeps what it dumped and says what happened; and, where the
environment exists (``make pysph``), a real run returns frames in the scene's order."""
from __future__ import annotations

import os
import stat

import numpy as np
import pytest

from sphbench.cases import load_case
from sphbench.scene_builder import build_scene
from sphbench.solvers import registry
from sphbench.solvers.interface import BackendError, RunInterrupted, SimulationBlowUp
from sphbench.solvers.pysph_adapter import backend as adapter


def _fake_python(tmp_path, body: str):
    """A stand-in for the PySPH environment's Python: answers the version probe, then runs ``body``."""
    path = tmp_path / "python"
    path.write_text(f'#!/bin/sh\nif [ "$1" = "-c" ]; then echo 1.0b2; exit 0; fi\n{body}\n')
    path.chmod(path.stat().st_mode | stat.S_IEXEC)
    return path


def _scene():
    run = load_case("dam_break", ["time.end=0.05", "sweep.resolution=[10]"]).runs()[0]
    return build_scene(run, {})


SCHEMES = [adapter.PySPHWCSPH, adapter.PySPHSISPH]


@pytest.mark.parametrize("name", ["pysph-wcsph", "pysph-sisph"])
def test_without_its_environment_the_backend_is_unavailable_and_says_how_to_build_it(name, tmp_path, monkeypatch,
                                                                                      capsys):
    monkeypatch.setenv("SPHBENCH_PYSPH_PYTHON", str(tmp_path / "nowhere" / "python"))
    assert name not in registry.available()              # not in the matrix
    with pytest.raises(BackendError, match="make pysph"):
        registry.get(name)
    from sphbench import cli

    assert cli.main(["backends"]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith(name))
    assert "unavailable" in line and "make pysph" in line


@pytest.mark.parametrize("cls", SCHEMES)
def test_a_crashing_pysph_process_is_a_typed_blow_up(cls, tmp_path, monkeypatch):
    monkeypatch.setenv("SPHBENCH_PYSPH_PYTHON", str(_fake_python(tmp_path, "kill -SEGV $$")))
    with pytest.raises(SimulationBlowUp) as info:
        cls().run(_scene())
    assert info.value.criterion == "external-crash" and "SIGSEGV" in str(info.value)
    assert info.value.partial is not None and len(info.value.partial.frame_times) == 0


@pytest.mark.parametrize("cls", SCHEMES)
def test_an_interrupted_pysph_run_is_stopped_and_keeps_its_frames(cls, tmp_path, monkeypatch):
    monkeypatch.setenv("SPHBENCH_PYSPH_PYTHON",
                       str(_fake_python(tmp_path, 'while true; do echo "PROGRESS 0.01"; sleep 0.1; done')))

    def stop(t, end, message=""):
        raise RunInterrupted("test stop", time=t)

    with pytest.raises(RunInterrupted) as info:
        cls().run(_scene(), stop)
    assert info.value.partial is not None


def test_a_collapsing_adaptive_step_stops_the_pysph_run_as_a_typed_blow_up(tmp_path, monkeypatch):
    # the driver's PROGRESS line: t, the mean of the last 200 steps, the steps so far
    monkeypatch.setenv("SPHBENCH_PYSPH_PYTHON", str(_fake_python(
        tmp_path, 'echo "PROGRESS 0.01 2e-5 300"; for i in $(seq 50); do echo "PROGRESS 0.02 1e-9 900"; sleep 0.05; done')))
    with pytest.raises(SimulationBlowUp) as info:
        adapter.PySPHWCSPH().run(_scene())
    assert info.value.criterion == "dt-collapsed" and info.value.time == pytest.approx(0.02)
    assert info.value.partial is not None


@pytest.mark.parametrize("line, options", [
    ("PROGRESS 0.02 1e-9 100", {}),                      # still in the first steps' ramp
    ("PROGRESS 0.02 2e-5 900", {}),                      # a healthy step
    ("PROGRESS 0.02 1e-9 900", {"dt_collapse": 0}),      # the guard off
])
def test_the_dt_collapse_guard_spares_the_ramp_a_healthy_step_and_its_off_switch(line, options, tmp_path,
                                                                                  monkeypatch):
    monkeypatch.setenv("SPHBENCH_PYSPH_PYTHON", str(_fake_python(tmp_path, f'echo "{line}"; echo "{line}"')))
    run = load_case("dam_break", ["time.end=0.05", "sweep.resolution=[10]"]).runs()[0]
    out = adapter.PySPHWCSPH().run(build_scene(run, options))     # the fake exits 0 with no dump
    assert len(out.frame_times) == 0


@pytest.mark.skipif(adapter.pysph_python() is None, reason="PySPH's environment is not built (make pysph)")
@pytest.mark.parametrize("cls", SCHEMES)
def test_a_pysph_dam_break_returns_frames_in_the_scenes_order(cls):
    scene = _scene()
    out = cls().run(scene)
    assert out.frame_times[0] == 0.0 and out.frame_times[-1] == pytest.approx(0.05)
    np.testing.assert_allclose(out.frames["x"][0], scene.position[:, 0])   # sid maps every particle back
    np.testing.assert_allclose(out.frames["y"][0], scene.position[:, 1])
    fluid = scene.kind == 0
    assert out.frames["x"][-1][fluid].max() > scene.position[fluid, 0].max() + scene.spacing   # the column collapses
    assert np.allclose(out.frames["x"][-1][~fluid], scene.position[~fluid, 0])               # walls stay
    assert out.info["steps"] > 0 and out.info["solver_wall_time_s"] > 0
    if cls is adapter.PySPHSISPH:      # PySPH iterates its pressure Poisson solve at least twice a step
        assert out.info["mean_correction_iterations"] >= 2
        assert len(out.diagnostics["correction_iterations"]) == len(out.step_times)


def _dump(path, x, y):
    arrays = {"x": np.asarray(x, float), "y": np.asarray(y, float), "u": np.zeros(len(x)), "v": np.zeros(len(x))}
    np.savez(path, particles=np.array({"fluid": {"arrays": arrays}}, dtype=object),
             solver_data=np.array({"t": 0.0}, dtype=object))


def test_a_dump_with_a_particle_outside_the_domain_stops_the_watch(tmp_path):
    """PySPH runs on after a particle has flown off (once for 400 s, until its neighbour search
    gave up); the adapter's watch reads its last complete dump while it runs."""
    scene = _scene()
    xmin, xmax, ymin, ymax = scene.bounds
    watch = adapter._DumpWatch(scene, tmp_path, every=0.0)
    _dump(tmp_path / "scene_0.npz", [0.5 * (xmin + xmax)], [0.5 * (ymin + ymax)])
    assert not watch.broken()                                  # one dump only: it may be half written
    _dump(tmp_path / "scene_10.npz", [xmax + 1.0], [0.0])      # the newest: not read yet
    assert not watch.broken()                                  # scene_0 is inside
    _dump(tmp_path / "scene_20.npz", [0.0], [0.0])
    assert watch.broken()                                      # scene_10 had one outside


def test_external_adapters_are_in_the_default_matrix_but_not_the_quick_one(monkeypatch):
    """An external solver's adapter whose environment is built (PySPH after make pysph) runs in
    the default matrix and the report, not in the quick one, whose gates are CI's."""
    from sphbench.matrix import expand
    from sphbench.solvers import registry

    import sys
    from pathlib import Path

    # an environment that looks built, whether or not make pysph has run here
    monkeypatch.setattr(adapter, "pysph_python", lambda: Path(sys.executable))
    monkeypatch.setattr(adapter, "pysph_version", lambda python: "1.0b2")
    built = dict(registry.available(), **{"pysph-wcsph": "built-in adapter (its environment exists)"})
    monkeypatch.setattr(registry, "available", lambda: built)
    default, skipped = expand(["dam_break"], None, "default")
    assert "pysph-wcsph" in {p.backend for p in default} | {s.backend for s in skipped}
    quick, skipped = expand(["dam_break"], None, "quick")
    assert "pysph-wcsph" not in {p.backend for p in quick} | {s.backend for s in skipped}
    assert {"isph-numba", "wcsph-numba"} <= {p.backend for p in quick}

