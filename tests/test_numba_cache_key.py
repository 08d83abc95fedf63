"""Numba's cache folder is keyed by the sources numba compiles: an edit to a kernel gives a
fresh cache, an edit to the PySPH adapter or the registry keeps it (the conformance kit is the
harness's, outside solvers/)."""
import os
import shutil
import subprocess
import sys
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


def test_the_cache_folder_follows_numba_settings_its_index_does_not_hold():
    """numba's cache index keys a function by signature, CPU and bytecode; the optimisation
    level and bounds checking change the code without changing that key, so they name the
    folder (a NUMBA_OPT=0 debugging run must not leave unoptimised code for the next)."""
    code = "import sphbench.solvers, numba; print(numba.config.CACHE_DIR)"
    folders = {}
    for name, env in (("default", {}), ("opt0", {"NUMBA_OPT": "0"}), ("bounds", {"NUMBA_BOUNDSCHECK": "1"})):
        full = {k: v for k, v in os.environ.items() if k not in ("NUMBA_OPT", "NUMBA_BOUNDSCHECK")}
        full.update(env)
        out = subprocess.run([sys.executable, "-c", code], env=full, capture_output=True, text=True, check=True)
        folders[name] = out.stdout.strip()
    assert len(set(folders.values())) == 3, folders
    assert all(f.startswith(folders["default"].split("-opt")[0]) for f in folders.values())
