"""The conformance kit: every built-in backend passes it; deliberately broken
backends fail it with a message naming the check; ``sphbench check`` on an
installed backend."""
from __future__ import annotations

import importlib
import sys

import numpy as np
import pytest

from sphbench import cli
from sphbench.solvers import registry
from sphbench.conformance import (CHECKS, ConformanceError, check_backend,
                                          parametrize_conformance)
from sphbench.conformance import scenes
from sphbench.solvers.interface import FLUID
from sphbench.solvers.wcsph_numba.backend import WCSPHNumba


@parametrize_conformance(sorted(registry.BUILTIN) + sorted(registry.EXPERIMENTAL))
def test_builtin_backend_conforms(backend, check):
    check(backend)


def test_wcsph_with_surface_tension_conforms():
    from sphbench.solvers.wcsph_numba.backend import WCSPHNumbaSurfaceTension
    report = check_backend(WCSPHNumbaSurfaceTension(), checks=["declared_modules_are_used", "mirror_symmetry"])
    assert report.passed, str(report)
    assert "surface_tension" in report.results[0].message


# ------------------------------------------------------------------ broken backends

class DropsMass(WCSPHNumba):
    """Loses the column's top row after the first frame (as if those particles had
    leaked out of the domain and been deleted)."""
    name = "drops-mass"

    def run(self, scene, progress=None):
        out = super().run(scene, progress)
        fluid = np.flatnonzero(scene.kind == FLUID)
        top = fluid[scene.position[fluid, 1] > scene.position[fluid, 1].max() - 0.5 * scene.spacing]
        out.frames["y"][1:, top] = scene.bounds[2] - 1.0
        return out


class IgnoresViscosity(WCSPHNumba):
    """Declares viscosity but runs without it."""
    name = "ignores-viscosity"

    def run(self, scene, progress=None):
        scene.physics = scene.physics - {"viscosity"}
        return super().run(scene, progress)


class OneSidedForce(WCSPHNumba):
    """Adds a force on fluid particles that is not paired (here: a spurious drag
    felt by the particles of the right half only)."""
    name = "one-sided-force"

    def run(self, scene, progress=None):
        out = super().run(scene, progress)
        right = scene.position[:, 0] > np.median(scene.position[:, 0])
        out.frames["u"][1:, right] *= 0.999
        return out


def test_a_backend_that_drops_mass_fails_mass_conservation():
    report = check_backend(DropsMass(), checks=["mass_conservation", "output_schema"])
    (failed,) = report.failed
    assert failed.name == "mass_conservation"
    assert "of the fluid mass is missing" in failed.message and "t = 0.01 s" in failed.message
    assert "FAIL mass_conservation" in str(report) and "drops-mass: FAILS 1 check(s)" in str(report)


def test_a_backend_that_ignores_a_declared_module_fails_honest_capabilities():
    with pytest.raises(ConformanceError) as exc:
        CHECKS["declared_modules_are_used"](IgnoresViscosity())
    assert str(exc.value) == ("declared_modules_are_used: module 'viscosity' is declared in supports but the "
                              "result is identical with it switched off")
    assert exc.value.check == "declared_modules_are_used"


def test_an_unpaired_force_fails_momentum_conservation():
    with pytest.raises(ConformanceError, match=r"^linear_momentum_conservation: total momentum changed by"):
        CHECKS["linear_momentum_conservation"](OneSidedForce())


def test_a_backend_that_runs_what_it_does_not_support_fails():
    class Accepts(WCSPHNumba):
        name = "accepts-anything"

        def run(self, scene, progress=None):
            if progress is not None:
                progress(0.0, scene.end_time, "started")
            scene.physics = scene.physics & super().supports
            return super().run(scene, progress)

    report = check_backend(Accepts(), checks=["undeclared_modules_are_refused"])
    assert report.failed[0].message == ("run accepted a scene needing undeclared module 'heat_conduction' "
                                        "(it must raise UnsupportedPhysics)")


def test_the_kit_scenes_are_what_the_checks_say():
    s = scenes.collapse({"gravity"})
    f = s.kind == FLUID
    assert s.n_fluid == 8 * 16 and s.n_particles < 1000
    j = scenes.mirror_partners(s)
    np.testing.assert_allclose(s.position[j, 0], -s.position[:, 0], atol=1e-12)
    np.testing.assert_allclose(s.velocity[j, 0], -s.velocity[:, 0], atol=1e-12)
    assert np.all(s.velocity[~f] == 0)
    p = scenes.patch(set(), velocity=(0.3, -0.2))
    assert p.n_particles == p.n_fluid == 100 and not p.walls
    assert np.ptp(p.velocity[:, 0]) > 0.03 and np.ptp(p.velocity[:, 1]) > 0.03    # not uniform


# ------------------------------------------------------------------ the command line

TOY_MODULE = '''
import numpy as np
from sphbench.solvers.interface import FLUID
from sphbench.solvers.wcsph_numba.backend import WCSPHNumba


class DropsMass(WCSPHNumba):
    name = "drops-mass"

    def run(self, scene, progress=None):
        out = super().run(scene, progress)
        fluid = np.flatnonzero(scene.kind == FLUID)
        out.frames["y"][1:, fluid[:3]] = np.nan
        return out
'''


@pytest.fixture
def installed_toy(tmp_path, monkeypatch):
    site = tmp_path / "site"
    (site / "broken_toy_backend").mkdir(parents=True)
    (site / "broken_toy_backend" / "__init__.py").write_text(TOY_MODULE)
    info = site / "broken_toy_backend-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: broken_toy_backend\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[sphbench.backends]\ndrops-mass = broken_toy_backend:DropsMass\n")
    monkeypatch.syspath_prepend(str(site))
    yield
    sys.modules.pop("broken_toy_backend", None)
    importlib.invalidate_caches()


def test_cli_check_names_the_failing_check(installed_toy, capsys):
    code = cli.main(["check", "drops-mass", "--only", "output_schema", "--only", "mass_conservation",
                     "--only", "determinism"])
    out = capsys.readouterr().out.splitlines()
    assert code == cli.EXIT_GATE
    assert [line.split(":")[0] for line in out[:3]] == ["FAIL output_schema", "FAIL mass_conservation",
                                                        "pass determinism"]
    assert "frame variable 'y' holds non-finite values" in out[0]
    assert out[-1] == "drops-mass: FAILS output_schema, mass_conservation"


def test_cli_check_passes_and_rejects_unknown_checks(capsys):
    assert cli.main(["check", "wcsph-numba", "--only", "determinism"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("pass determinism: bitwise identical") and out[-1] == "wcsph-numba: conforms"
    assert cli.main(["check", "wcsph-numba", "--only", "nonesuch"]) == cli.EXIT_INPUT
    assert "unknown check(s) nonesuch" in capsys.readouterr().err
    assert cli.main(["check", "no-such-backend"]) == cli.EXIT_INPUT
