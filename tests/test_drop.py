"""Surface tension on its own: a drop at rest against Young-Laplace (R0 = 20 d,
0.4 s instead of the case's 0.6 s, over [0.2, 0.4] s), with its momentum and symmetry,
its spurious currents, and an elliptical
water drop's mode-2 period against Rayleigh/Lamb (R0 = 10 d).  The default capillary
force of a free drop is 'surface-energy' (the case's 0.6 s: -1.0 % at R0 = 10 d, +0.2 %
at 20 d; the fitted 'kernel-gradient' +6.0 % and +2.9 %)."""
import numpy as np
import pytest

from sphbench.cases import load_case
from sphbench.runner import run_one


@pytest.fixture(scope="module")
def coarse_drop(tmp_path_factory):
    case = load_case("drop_at_rest", ["time.end=0.4", "metrics.window=[0.2,0.4]"])
    run = case.runs({"resolution": 20})[0]
    return run_one(run, out_dir=tmp_path_factory.mktemp("runs"), progress=False)


def test_drop_pressure_jump_within_its_gate_at_coarse_resolution(coarse_drop):
    ds = coarse_drop.dataset
    assert ds.attrs["status"] == "ok"
    # Young-Laplace gamma/R0 for the oil (gamma = 20.9e-3 N/m), R0 from the drop's area
    R0 = float(ds["drop_radius_m"])
    assert abs(float(ds["pressure_jump_pa"]) - 20.9e-3 / R0) / (20.9e-3 / R0) < 0.05
    assert float(ds["pressure_jump_rel_error"]) == pytest.approx(float(ds["pressure_jump_pa"]) * R0 / 20.9e-3 - 1)


def test_drop_keeps_its_centre_and_stays_round(coarse_drop):
    ds = coarse_drop.dataset
    fluid = ds["kind"].values == "fluid"
    x, y = ds["x"].values[:, fluid], ds["y"].values[:, fluid]
    R0 = float(ds["drop_radius_m"])
    # no external force: the centre of mass stays put (momentum conservation)
    assert float(ds["centre_drift_over_R0"]) < 0.01
    # round: the deformation I_xx - I_yy stays a tiny fraction of R0^2
    D = ((x - x.mean(1, keepdims=True)) ** 2).mean(1) - ((y - y.mean(1, keepdims=True)) ** 2).mean(1)
    assert np.max(np.abs(D)) < 1e-3 * R0 ** 2
    # the background spurious current (RMS over the frames' particles): small against the
    # capillary speed gamma/mu (0.22 m/s for the oil); measured 0.0025.  Not its maximum:
    # the surface-energy force throws bursts (u_max 0.11-0.16 m/s for ~3 ms, Ca 0.46-0.49 at
    # R0 = 10 and 20 d, at random times) when a particle of the second layer joins the
    # outermost one under a gap and the polygon's new dent pulls it out: a known defect
    # (issue 15), which the metric spurious_capillary_number (every step) reports
    assert float(ds["spurious_capillary_number_rms"]) < 0.01


def test_water_drop_oscillates_at_the_rayleigh_lamb_period(tmp_path):
    """Mode 2 of a 2D drop: omega^2 = 6 gamma / (rho R0^3) (Rayleigh 1879, Lamb 1932), computed
    here from the water's properties independently of the metric's reference."""
    run = load_case("drop_oscillation").runs({"resolution": 10})[0]
    ds = run_one(run, out_dir=tmp_path, progress=False).dataset
    assert ds.attrs["status"] == "ok"
    R0 = float(ds["drop_radius_m"])
    period = 2 * np.pi / np.sqrt(6 * 72.0e-3 / (997.0 * R0 ** 3))
    assert float(ds["period_ref_s"]) == pytest.approx(period, rel=1e-3)
    assert abs(float(ds["period_s"]) / period - 1) < 0.10
    assert float(ds["oscillation_half_periods"]) >= 4
    # no resultant: the centre stays put without removing any net force
    assert float(ds["centre_drift_over_R0"]) < 1e-6
