"""A run interrupted part-way and resumed (``sphbench run --resume``) continues the flow it
left: the joined result has every frame and every step of one uninterrupted run, the same
front and the same state at the end to within the rounding of a rebuilt neighbour list;
and a run that cannot be resumed is refused in one line."""
from __future__ import annotations

import json

import numpy as np
import pytest

from sphbench import runner
from sphbench.cases import load_case
from sphbench.resume import ResumeError
from sphbench.solvers.interface import BackendOptionError, RunInterrupted

SHORT = ["time.end=0.1", "sweep.resolution=[10]"]     # a coarse dam break, past its first surge


def _stop_after(t_stop):
    def progress(t, end, message=""):
        if t >= t_stop:
            raise RunInterrupted(f"test stop at t = {t:g} s", time=t)
    return progress


def test_a_resumed_dam_break_continues_the_uninterrupted_run(tmp_path):
    run = load_case("dam_break", SHORT).runs()[0]
    whole = runner.run_one(run, "isph-numba", out_dir=tmp_path / "whole", progress=False)
    assert whole.status == "ok"
    part = runner.run_one(run, "isph-numba", out_dir=tmp_path / "parts", progress=_stop_after(0.05))
    assert part.status == "interrupted"
    t_cut = float(part.dataset.time[-1])
    assert 0.05 <= t_cut < 0.1
    joined = runner.run_one(run, "isph-numba", out_dir=tmp_path / "parts", progress=False, resume=True)
    assert joined.status == "ok"
    a, b = whole.dataset, joined.dataset
    np.testing.assert_allclose(b.time.values, a.time.values, rtol=0, atol=1e-12)
    assert b.sizes["step"] == a.sizes["step"] and int(b.attrs["steps"]) == int(a.attrs["steps"])
    np.testing.assert_allclose(b.step_time.values, a.step_time.values, rtol=0, atol=1e-12)
    # up to the cut, the same run; after it, the same flow (a rebuilt neighbour list reorders sums)
    cut = int(np.searchsorted(a.time.values, t_cut))
    for var in ("x", "y", "u", "v"):
        np.testing.assert_array_equal(b[var].values[:cut + 1], a[var].values[:cut + 1])
    fluid = a.kind.values == "fluid"
    d = float(a.attrs["spacing_m"])
    gap = np.hypot(b.x.values[-1] - a.x.values[-1], b.y.values[-1] - a.y.values[-1])[fluid]
    assert gap.max() < 1e-6 * d, gap.max() / d
    assert abs(joined.metrics["front_rms_rel_dev"] - whole.metrics["front_rms_rel_dev"]) < 1e-6
    parts = json.loads(b.attrs["resumed_from"])
    assert len(parts) == 1 and parts[0]["end_time_s"] == pytest.approx(t_cut)
    assert float(b.attrs["wall_time_s"]) >= parts[0]["wall_time_s"]


def test_nothing_to_resume_and_a_backend_that_cannot_resume_are_refused(tmp_path):
    run = load_case("dam_break", SHORT).runs()[0]
    with pytest.raises(ResumeError, match="nothing to resume"):
        runner.run_one(run, "isph-numba", out_dir=tmp_path, progress=False, resume=True)
    with pytest.raises(BackendOptionError, match="cannot resume"):
        runner.run_one(run, "wcsph-numba", out_dir=tmp_path, progress=False, resume=True)
    stefan = load_case("stefan").runs()[0]
    with pytest.raises(BackendOptionError, match="heat conduction"):
        runner.run_one(stefan, "isph-numba", out_dir=tmp_path, progress=False, resume=True)
