"""The impact case's wall-pressure probe and metrics, checked against independent references:
the probe on a tank at rest reads the hydrostatic pressure; a synthetic flow carrying
Buchner's measured pressures scores near zero deviation, and one at half the pressure scores
-50 % (the metric can fail)."""
from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

from sphbench import runner
from sphbench.cases import load_case
from sphbench.metrics import impact
from sphbench.reference_data import buchner_impact


def test_the_probe_reads_the_hydrostatic_pressure_at_a_wall(tmp_path):
    from test_bench import TINY     # a tiny tank at rest (0.3 s)

    case_file = tmp_path / "tiny_tank.toml"
    case_file.write_text(TINY)
    run = load_case(str(case_file)).runs()[0]
    res = runner.run_one(run, "isph-numba", out_dir=tmp_path, progress=False)
    ds = res.dataset
    W, H = run.geometry["fluid"][0]["size"]
    g, rho = float(run.physics["gravity"]), 997.0
    late = ds.isel(time=slice(-3, None))
    for frac in (0.2, 0.4, 0.6):
        y = frac * H
        assert impact.probe_pressure(late, (W, y)).mean() == pytest.approx(rho * g * (H - y), rel=0.05), frac
    assert impact.probe_pressure(late, (W, 3 * H)).max() == 0.0          # a dry sensor reads 0


def _synthetic(scale: float) -> tuple[xr.Dataset, object]:
    """Fluid particles at rest next to the far wall, carrying Buchner's P1 trace below y = 0.35 m
    and P2's above it (times ``scale``), sampled every 0.02 in t* as the case's frames are."""
    run = load_case("dam_break_impact").runs({"resolution": 40})[0]
    H, g, rho, d = 0.6, 9.81, 997.0, 0.015
    xs, ys = np.meshgrid(np.arange(3.22 - 0.3 + d / 2, 3.22, d), np.arange(d / 2, 0.8, d))
    x, y = xs.ravel(), ys.ravel()
    t_star = np.arange(0.0, 7.6 + 1e-9, 0.02)
    p1, p2 = (buchner_impact.load_sensor(s) for s in ("P1", "P2"))
    lo = np.interp(t_star, p1["t_star"], p1["p_star"], left=0.0, right=0.0)
    hi = np.interp(t_star, p2["t_star"], p2["p_star"], left=0.0, right=0.0)
    p = scale * rho * g * H * np.where(y[None, :] < 0.35, lo[:, None], hi[:, None])
    n, nt = len(x), len(t_star)
    ds = xr.Dataset({"x": (("time", "particle"), np.tile(x, (nt, 1))), "y": (("time", "particle"), np.tile(y, (nt, 1))),
                     "p": (("time", "particle"), p), "rho": (("time", "particle"), np.full((nt, n), rho)),
                     "kind": ("particle", np.zeros(n, np.int8)), "mass": ("particle", np.full(n, rho * d * d))},
                    coords={"time": t_star / np.sqrt(g / H)})
    ds.attrs.update(spacing_m=d, materials=json.dumps([{"name": "water", "density": rho, "kinematic_viscosity": 1.0e-6}]), walls="[]")
    return ds, run


def test_a_flow_carrying_the_measured_pressures_scores_near_zero_and_half_of_them_fails():
    ds, run = _synthetic(1.0)
    m = {k: v[0] for k, v in impact.compute(ds, run).items()}
    # frames every 0.02 in t* sample the digitised trace, whose points zigzag on shorter scales
    # (5.81-5.84: 0.83, 0.74, 0.88): that alone leaves 0.043 at P1, against 0.3-1.0 for the runs
    assert m["p1_rms_dev"] < 0.05 and m["p2_rms_dev"] < 0.01
    assert abs(m["p1_plateau_rel_dev"]) < 0.01 and abs(m["p1_arrival_dev"]) < 0.02
    assert m["p1_second_peak"] <= m["p1_second_peak_exp"] + 1e-9        # frames can only miss a peak
    assert m["scattered_particles_max"] == 0
    half, run = _synthetic(0.5)
    m = {k: v[0] for k, v in impact.compute(half, run).items()}
    assert m["p1_plateau_rel_dev"] == pytest.approx(-0.5, abs=0.01)
    assert m["p1_rms_dev"] > 0.2
    gates = runner.evaluate_gates(run.case, m)
    assert gates and not all(g["passed"] for g in gates)                # the case's gates catch it
