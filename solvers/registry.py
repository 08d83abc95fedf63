"""Backends by name: the built-in ones and those third-party packages register
through the entry-point group ``sphbench.backends``.

An entry point names a backend class (or a ready instance), e.g. in the
third party's pyproject.toml::

    [project.entry-points."sphbench.backends"]
    my-solver = "my_package.backend:MySolver"

Built-in backends are imported only when asked for, so listing backends does
not compile anything.
"""
from __future__ import annotations

from importlib import import_module
from importlib.metadata import entry_points

from .interface import BackendError

ENTRY_POINT_GROUP = "sphbench.backends"

BUILTIN = {
    "isph-numba": "sphbench.solvers.isph_numba.backend:ISPHNumba",
    "wcsph-numba": "sphbench.solvers.wcsph_numba.backend:WCSPHNumba",
}


class UnknownBackend(BackendError):
    """No backend of that name is installed."""


def _load(target: str):
    module, _, attr = target.partition(":")
    return getattr(import_module(module), attr)


def _instantiate(obj):
    return obj() if isinstance(obj, type) else obj


def available() -> dict[str, str]:
    """name -> where it comes from ("built-in" or the distribution's entry point)."""
    out = {name: "built-in" for name in BUILTIN}
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        out.setdefault(ep.name, f"entry point {ep.value}")
    return out


def get(name: str):
    """An instance of the backend called ``name``; :class:`UnknownBackend` if none is."""
    if name in BUILTIN:
        return _instantiate(_load(BUILTIN[name]))
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        if ep.name == name:
            try:
                backend = _instantiate(ep.load())
            except Exception as exc:  # a broken third-party package
                raise UnknownBackend(f"backend '{name}' is registered ({ep.value}) but failed to load: {exc}") from exc
            for attr in ("name", "version", "supports", "run"):
                if not hasattr(backend, attr):
                    raise UnknownBackend(f"backend '{name}' ({ep.value}) has no attribute '{attr}' "
                                         "required by sphbench.solvers.interface")
            return backend
    raise UnknownBackend(f"no backend named '{name}' is installed; available: {', '.join(sorted(available()))}")
