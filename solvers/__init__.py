"""sphbench.solvers: the backend interface (``interface``), the registry of
backends (``registry``), numerics shared between backends (``common``) and the
built-in backends (``isph_numba``, ...).

Numba caches compiled functions on disk (``cache=True``) but only checks the
source file of the function itself, not the files of the functions it calls;
an edit to a shared kernel would then silently run stale machine code.  So the
cache directory is keyed by a hash of every source file of this package that
numba compiles or that compiled code reads (``NOT_COMPILED`` lists the rest: the
registry and the PySPH adapter, whose edits leave the cache as
it was): any edit to those gives a fresh cache, and so does another optimisation level,
bounds checking or debug information (``_compile_settings``).  Set ``SPHBENCH_NUMBA_CACHE`` to move the cache root
(default ``~/.cache/sphbench/numba``).
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path


#: parts of this package with no numba code, never imported by numba code
NOT_COMPILED = ("registry.py", "pysph_adapter")


def _source_hash(root: Path | None = None) -> str:
    h = hashlib.sha256()
    root = root or Path(__file__).parent
    for path in sorted(root.rglob("*.py")):
        if path.relative_to(root).parts[0] in NOT_COMPILED:
            continue
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def _compile_settings() -> str:
    """numba's settings that change the machine code it caches but are not in its cache's
    index key (which holds the signature, the CPU and the bytecode): the optimisation level,
    bounds checking and debug information.  Part of the cache folder's name, so that a run
    with ``NUMBA_OPT=0`` or ``NUMBA_BOUNDSCHECK=1`` (a debugging session) neither reuses the
    optimised code nor leaves its own for the runs without."""
    from numba.core import config

    return f"opt{int(config.OPT)}-bounds{int(bool(config.BOUNDSCHECK))}-debug{int(bool(config.DEBUGINFO_DEFAULT))}"


def _configure_numba_cache() -> None:
    import numba

    base = Path(os.environ.get("SPHBENCH_NUMBA_CACHE", Path.home() / ".cache" / "sphbench" / "numba"))
    numba.config.CACHE_DIR = str(base / f"{_source_hash()}-{_compile_settings()}")


_configure_numba_cache()
