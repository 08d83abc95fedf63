"""Surface tension where the surface meets a wall: a half-drop on a neutral wall, no
gravity (benchmarks/cases/sessile_drop.toml, R0 = 20 d, 0.6 s, ~6 s on two cores).
At R0 = 10 d the cap is not circular near the contact line: the metric's height-and-base
construction and the circle fit below differed by 4.8-5.0 degrees there (0.2 at 20 d).

Independent references: Young's equation (a neutral wall holds the contact angle at 90
degrees, so the half-disc is the equilibrium) and Young-Laplace gamma/R for the cap,
with R computed here from the particles' own extent."""
import numpy as np
import pytest

from sphbench.cases import load_case
from sphbench.runner import run_one


@pytest.fixture(scope="module")
def half_drop(tmp_path_factory):
    run = load_case("sessile_drop").runs({"resolution": 20})[0]
    return run_one(run, out_dir=tmp_path_factory.mktemp("runs"), progress=False).dataset


def test_half_drop_keeps_its_contact_angle_on_a_neutral_wall(half_drop):
    """The fitted kernel-gradient force spread it to 74 degrees, free chain ends to 54."""
    ds = half_drop
    assert ds.attrs["status"] == "ok"
    assert ds.attrs["info_option_capillary_force"] == "surface-energy"
    fluid = ds["kind"].values == "fluid"
    d = float(ds.attrs["spacing_m"])
    x, y = ds["x"].values[:, fluid], ds["y"].values[:, fluid]
    surface = ds["is_surface"].values[:, fluid] == 1
    angles = []
    for k in np.flatnonzero(ds["time"].values >= 0.3):
        # an algebraic least-squares circle (x^2 + y^2 + D x + E y + F = 0) through the surface
        # particles off the wall: the contact angle from its centre's height, cos(theta) = -y_c/R
        # (independent of the metric's height-and-base construction)
        m = surface[k] & (y[k] > 1.5 * d)
        A = np.column_stack([x[k][m], y[k][m], np.ones(m.sum())])
        D, E, F = np.linalg.lstsq(A, -(x[k][m] ** 2 + y[k][m] ** 2), rcond=None)[0]
        yc, R = -E / 2, np.sqrt(D * D / 4 + E * E / 4 - F)
        angles.append(np.degrees(np.arccos(np.clip(-yc / R, -1, 1))))
    assert abs(np.mean(angles) - 90.0) < 10.0
    # the metric's estimate (from the height and base) agrees with the fitted circle's
    assert abs(float(ds["contact_angle_deg"]) - np.mean(angles)) < 5.0
    # nothing behind the wall, and the liquid stays on it (no particle lifted off and away)
    assert float(ds["wall_crossings"]) == 0
    assert np.all(y[-1] > 0) and y[-1].min() < d


def test_half_drop_pressure_is_young_laplace_for_its_cap(half_drop):
    """Interior pressure against gamma / R of the cap (oil: gamma = 20.9e-3 N/m), within the
    case's gate (5 %): -0.8 % at R0 = 20 d (+2.4 to +5.1 % at 10 d); the fitted
    kernel-gradient force gave -27 % at 10 d and -16 % at 20 d."""
    ds = half_drop
    assert abs(float(ds["pressure_jump_rel_error"])) < 0.05
