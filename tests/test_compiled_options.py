"""A compiled function's machine code depends on its source and argument types only, not on
which function was compiled before it: numba gives a callee that leaves ``fastmath``,
``error_model`` or ``forceinline`` unset its caller's (and caches the callee under its types
alone), so every compiled function of ``solvers`` states them (``common.compiled``)."""
import ast
import gc
import importlib
import pkgutil
from pathlib import Path

import numpy as np
from numba import njit
from numba.core.registry import CPUDispatcher

import sphbench.solvers as solvers
from sphbench.solvers.common.compiled import STATED, options

SOLVERS = Path(solvers.__file__).parent


def _modules():
    for info in pkgutil.walk_packages([str(SOLVERS)], prefix="sphbench.solvers."):
        if ".pysph_adapter" in info.name:
            continue
        yield importlib.import_module(info.name)


def test_every_compiled_function_of_the_package_states_the_inheritable_options():
    """Every dispatcher of the package's modules, those at module level and those a factory
    made (the step loops, compiled with or without the capillary force)."""
    modules = list(_modules())
    at_module_level = [d for m in modules for d in vars(m).values()
                       if isinstance(d, CPUDispatcher) and d.py_func.__module__ == m.__name__]
    made = [d for d in gc.get_objects() if isinstance(d, CPUDispatcher)
            and getattr(d.py_func, "__module__", "").startswith("sphbench.solvers.")]
    assert len(at_module_level) > 100  # the package's compiled functions were found (122 in 2026-12)
    assert sum("<locals>" in d.py_func.__qualname__ for d in made) >= 3  # and the factories' too
    for d in made:
        name = f"{d.py_func.__module__}.{d.py_func.__qualname__}"
        missing = ({"fastmath"} | set(STATED)) - set(d.targetoptions)
        assert not missing, f"{name} leaves {sorted(missing)} to numba"
        assert type(d._cache).__name__ == "FunctionCache", f"{name} is not cached"


def test_no_module_of_the_package_compiles_with_numba_directly():
    for path in sorted(SOLVERS.rglob("*.py")):
        if path.name == "compiled.py" or "pysph_adapter" in path.parts:
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("numba"):
                names = {a.name for a in node.names}
                assert not names & {"njit", "jit", "generated_jit"}, f"{path} imports {names} from numba"
            if isinstance(node, ast.Attribute) and node.attr in {"njit", "jit"}:
                assert False, f"{path}:{node.lineno} calls numba.{node.attr}"


# The mechanism, on a helper of this test module: compiled first from a caller with
# fastmath, numba's own njit helper takes the caller's flags; the package's does not.

def _slope(q):
    a = max(2.0 - q, 0.0)
    return 3.0 * q * q - 0.75 * a * a


def _callers(helper):
    @njit(fastmath={"reassoc"})
    def pair_sum(qs):
        s = 0.0
        for q in qs:
            s += helper(q)
        return s

    return pair_sum


def test_a_helper_compiled_here_keeps_its_own_fastmath_whoever_calls_it_first():
    # (not cached: a helper loaded from the disk cache would not be compiled through its caller)
    plain = njit(_slope)
    stated = njit(**{**options(), "cache": False})(_slope)
    qs = np.linspace(0.0, 2.0, 7)
    for helper in (plain, stated):
        _callers(helper)(qs)
    ir_plain = "\n".join(r.library.get_llvm_str() for r in plain.overloads.values())
    ir_stated = "\n".join(r.library.get_llvm_str() for r in stated.overloads.values())
    assert "reassoc" in ir_plain  # numba's inheritance: the helper took the caller's flags
    assert "reassoc" not in ir_stated
