"""A compiled function's machine code depends on its source and argument types only, not on
which function was compiled before it: numba gives a callee that leaves ``fastmath``,
``error_model`` or ``forceinline`` unset its caller's (and caches the callee under its types
alone), so every compiled function of ``solvers`` states them (``common.compiled``)."""
import ast
import importlib
import pkgutil
from pathlib import Path

import numpy as np
from numba import njit
from numba.core.registry import CPUDispatcher

import sphbench.solvers as solvers
from sphbench.solvers.common.compiled import STATED, compiled

SOLVERS = Path(solvers.__file__).parent


def _modules():
    for info in pkgutil.walk_packages([str(SOLVERS)], prefix="sphbench.solvers."):
        if ".pysph_adapter" in info.name:
            continue
        yield importlib.import_module(info.name)


def test_every_compiled_function_of_the_package_states_the_inheritable_options():
    seen = 0
    for module in _modules():
        for name, value in vars(module).items():
            if isinstance(value, CPUDispatcher) and value.py_func.__module__ == module.__name__:
                seen += 1
                stated = set(value.targetoptions)
                missing = ({"fastmath"} | set(STATED)) - stated
                assert not missing, f"{module.__name__}.{name} leaves {sorted(missing)} to numba"
                assert type(value._cache).__name__ == "FunctionCache", f"{module.__name__}.{name} is not cached"
    assert seen > 80  # the package's compiled functions were found (119 decorators in 2026-12)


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
    plain = njit(_slope)
    stated = compiled()(_slope)
    qs = np.linspace(0.0, 2.0, 7)
    for helper in (plain, stated):
        _callers(helper)(qs)
    ir_plain = "\n".join(r.library.get_llvm_str() for r in plain.overloads.values())
    ir_stated = "\n".join(r.library.get_llvm_str() for r in stated.overloads.values())
    assert "reassoc" in ir_plain  # numba's inheritance: the helper took the caller's flags
    assert "reassoc" not in ir_stated
