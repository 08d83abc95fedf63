"""Numba's cache folder is keyed by the sources numba compiles: an edit to a kernel gives a
fresh cache, an edit to the PySPH adapter or the registry keeps it (the conformance kit is the
harness's, outside solvers/)."""
import shutil
from pathlib import Path

import sphbench.solvers as solvers


def test_the_cache_key_follows_compiled_sources_only(tmp_path):
    root = tmp_path / "solvers"
    shutil.copytree(Path(solvers.__file__).parent, root, ignore=shutil.ignore_patterns("__pycache__"))
    key = solvers._source_hash(root)
    (root / "pysph_adapter" / "driver.py").write_text("# edited\n", encoding="utf-8")
    (root / "registry.py").write_text("# edited\n", encoding="utf-8")
    assert solvers._source_hash(root) == key
    kernels = root / "common" / "kernels.py"
    kernels.write_text(kernels.read_text() + "\n# edited\n")
    assert solvers._source_hash(root) != key
