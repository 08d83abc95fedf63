"""The worked example of the README's 'Adding a backend' (examples/example_backend):
found through the entry point its pyproject.toml declares, listed by
``sphbench backends``, and passing the conformance kit.

Installing it with pip takes ~15 s (a wheel build); the test instead puts the
package's folder on sys.path with a dist-info holding exactly the entry point of
its pyproject.toml, which is what pip would write.
"""
from __future__ import annotations

import importlib
import sys
import tomllib
from pathlib import Path

import pytest

from sphbench import cli
from sphbench.solvers import registry
from sphbench.conformance import check_backend

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "example_backend"


@pytest.fixture
def example_installed(tmp_path, monkeypatch):
    meta = tomllib.loads((EXAMPLE / "pyproject.toml").read_text())
    (name, target), = meta["project"]["entry-points"]["sphbench.backends"].items()
    info = tmp_path / f"sphbench_example_backend-{meta['project']['version']}.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {meta['project']['name']}\n"
                                   f"Version: {meta['project']['version']}\n")
    (info / "entry_points.txt").write_text(f"[sphbench.backends]\n{name} = {target}\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.syspath_prepend(str(EXAMPLE))
    yield name
    for mod in [m for m in sys.modules if m.startswith("sphbench_example_backend")]:
        sys.modules.pop(mod)
    importlib.invalidate_caches()


def test_the_example_is_listed(example_installed, capsys):
    assert example_installed == "example-wcsph"
    assert registry.available()["example-wcsph"] == "entry point sphbench_example_backend.backend:ExampleWCSPH"
    assert cli.main(["backends"]) == 0
    out = capsys.readouterr().out
    assert "example-wcsph 0.1.0 (entry point sphbench_example_backend.backend:ExampleWCSPH)" in out
    assert "  supports: free_surface, gravity, viscosity" in out


def test_the_example_passes_the_kit(example_installed):
    report = check_backend("example-wcsph")
    assert report.passed, str(report)
    assert {r.status for r in report.results} == {"pass"}
