"""The package's layers: the backends (``solvers/``) import nothing from the harness
(``benchmarks/sphbench``) or from ``reference_data``, so that a backend can be read, tested and
shipped on its own; and the harness's modules import one another without a cycle."""
from __future__ import annotations

import ast
import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _imports(path: Path, package: str) -> set[str]:
    """The absolute module names ``path`` (a module of ``package``; for an ``__init__.py``, the
    package itself) imports, top level or not; relative imports resolved as Python does."""
    tree = ast.parse(path.read_text(), filename=str(path))
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                mod = importlib.util.resolve_name("." * node.level + (node.module or ""), package)
            else:
                mod = node.module or ""
            out.add(mod)
            out.update(f"{mod}.{a.name}" for a in node.names)
    return out


def _modules(folder: Path, package: str) -> dict[str, Path]:
    mods = {}
    for p in folder.rglob("*.py"):
        rel = p.relative_to(folder).with_suffix("").parts
        name = ".".join((package,) + tuple(x for x in rel if x != "__init__"))
        pkg = name if p.name == "__init__.py" else name.rpartition(".")[0]
        mods[name] = (p, pkg)
    return mods


def test_solvers_import_nothing_from_the_harness():
    bad = []
    for name, (path, pkg) in _modules(ROOT / "solvers", "sphbench.solvers").items():
        for imp in _imports(path, pkg):
            if imp.startswith("sphbench") and not imp.startswith("sphbench.solvers"):
                bad.append(f"{path.relative_to(ROOT)} imports {imp}")
    assert not bad, "\n".join(bad)


def test_the_layer_check_sees_a_forbidden_import(tmp_path):
    """The check above can fail: a relative import that climbs out of solvers/ is caught."""
    pkg = tmp_path / "solvers" / "demo"
    pkg.mkdir(parents=True)
    (pkg / "bad.py").write_text("from ...cases import load_case\nimport sphbench.runner\n")
    found = _imports(pkg / "bad.py", "sphbench.solvers.demo")
    assert "sphbench.cases" in found and "sphbench.runner" in found
    # in a package's __init__.py the package is the anchor: two dots climb to sphbench
    (pkg / "__init__.py").write_text("from .. import interface\nfrom ..common import kernels\nfrom ...cases import x\n")
    found = _imports(pkg / "__init__.py", "sphbench.solvers.demo")
    assert {"sphbench.solvers.interface", "sphbench.solvers.common.kernels", "sphbench.cases"} <= found


def test_the_harness_has_no_import_cycle():
    mods = _modules(ROOT / "benchmarks" / "sphbench", "sphbench")
    graph = {}
    for name, (path, pkg) in mods.items():
        deps = set()
        for imp in _imports(path, pkg):
            # the longest harness module the import names (a module, or a name inside one)
            while imp and imp not in mods:
                imp = imp.rpartition(".")[0]
            if imp and imp != name and not name.startswith(imp + ".") and not imp.endswith("__init__"):
                deps.add(imp)
        graph[name] = deps
    # a package's __init__ importing its own submodules is not a cycle of ideas: drop package nodes' edges into themselves
    state, stack, cycles = {}, [], []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for m in graph.get(n, ()):
            if state.get(m) == 1:
                cycles.append(" -> ".join(stack[stack.index(m):] + [m]))
            elif m not in state:
                visit(m)
        stack.pop()
        state[n] = 2

    for n in sorted(graph):
        if n not in state:
            visit(n)
    assert not cycles, "\n".join(cycles)
