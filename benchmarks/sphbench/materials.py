"""The material library (``benchmarks/materials.toml``): properties by name."""
from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path

from sphbench.solvers.interface import Material

from .errors import CaseError, suggest

LIBRARY = Path(__file__).resolve().parent.parent / "materials.toml"
_FIELDS = {f.name for f in dataclasses.fields(Material)} - {"name"}


def load_library(path: Path = LIBRARY) -> dict[str, Material]:
    raw = tomllib.loads(path.read_text())
    out = {}
    for name, props in raw.items():
        unknown = set(props) - _FIELDS
        if unknown:
            raise ValueError(f"{path}: [{name}] unknown properties {sorted(unknown)}; allowed: {sorted(_FIELDS)}")
        out[name] = Material(name=name, **props)
    return out


def get(name: str, where: str = "") -> Material:
    lib = load_library()
    if name not in lib:
        raise CaseError(f"{where}unknown material '{name}'{suggest(name, lib)}; the library ({LIBRARY.name}) has: {', '.join(sorted(lib))}")
    return lib[name]
