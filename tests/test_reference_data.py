"""Checks of sphbench.reference_data against independent numbers.

Tabulated values come from the project's source notes (computed there with
other tools); the remaining checks verify that each solution satisfies its own
governing equation, conservation law or interface condition numerically.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from sphbench.reference_data import huppert_slope, hydrostatic, martin_moyce, neumann_stefan

G = 9.81


# --------------------------------------------------------------------------- Martin & Moyce

@pytest.mark.parametrize("name, n", [("figure3", 15), ("stations", 14)])
def test_mm_loader_shape_units_and_attrs(name, n):
    ds = martin_moyce.load_front(name)
    assert ds.sizes == {"T": n}
    assert ds["Z"].dims == ("T",)
    for var in ("T", "Z"):
        assert ds[var].attrs["units"] == "1"
        assert ds[var].attrs["long_name"]
        assert ds[var].attrs["definition"]
    assert ds.attrs["doi"] == "10.1098/rsta.1952.0006"
    assert "Martin" in ds.attrs["citation"] and "Moyce" in ds.attrs["citation"]
    assert "provenance" in ds.attrs and "caveat" in ds.attrs
    assert ds.attrs["n2"] == 2.0
    assert ds.attrs["a_m"] == pytest.approx(2.25 * 0.0254)
    assert np.all(np.diff(ds["T"]) > 0) and np.all(np.diff(ds["Z"]) > 0)


def test_mm_values_and_defaults():
    ds = martin_moyce.load_front()
    assert ds.attrs["dataset"] == "figure3"
    assert (ds["T"][0], ds["Z"][0]) == (0.832, 1.217)
    assert (ds["T"][-1], ds["Z"][-1]) == (9.237, 13.970)
    st_ = martin_moyce.load_front("stations")
    assert (st_["T"][0], st_["Z"][0]) == (0.0, 1.0)
    with pytest.raises(ValueError):
        martin_moyce.load_front("trixi")


def test_mm_netcdf_round_trip(tmp_path):
    ds = martin_moyce.load_front()
    path = tmp_path / "mm.nc"
    ds.to_netcdf(path)
    import xarray as xr
    with xr.open_dataset(path) as back:
        assert back.attrs["n2"] == 2.0
        np.testing.assert_array_equal(back["Z"], ds["Z"])


def test_mm_data_sets_agree_and_ritter_is_upper_bound():
    fig, sta = martin_moyce.load_front("figure3"), martin_moyce.load_front("stations")
    inside = (sta["T"] >= fig["T"][0]) & (sta["T"] <= fig["T"][-1])
    T = sta["T"].values[inside.values]
    assert len(T) >= 10
    assert np.max(np.abs(sta["Z"].values[inside.values] - np.interp(T, fig["T"], fig["Z"]))) < 0.1
    for ds in (fig, sta):
        assert np.all(ds["Z"].values <= martin_moyce.ritter_front(ds["T"].values) + 1e-12)
    late_slope = np.polyfit(fig["T"][-5:], fig["Z"][-5:], 1)[0]
    assert 1.5 < late_slope < 2.0


def test_ritter_front():
    np.testing.assert_allclose(martin_moyce.ritter_front([0.0, 1.0, 2.5]), [1.0, 3.0, 6.0])


@settings(max_examples=50, deadline=None)
@given(t=st.floats(0.0, 10.0), a=st.floats(0.01, 1.0), n2=st.floats(0.25, 4.0))
def test_mm_time_round_trip(t, a, n2):
    T = martin_moyce.dimensionless_time(t, a, n2, G)
    assert martin_moyce.dimensional_time(T, a, n2, G) == pytest.approx(t, rel=1e-12, abs=1e-15)


def test_mm_time_identities():
    a = 0.05715
    t = np.array([0.0, 0.05, 0.1, 0.4])
    np.testing.assert_allclose(martin_moyce.dimensionless_time(t, a, 2.0, G), t * np.sqrt(2 * G / a), rtol=1e-14)
    np.testing.assert_allclose(martin_moyce.dimensionless_time(t, a, 1.0, G), t * np.sqrt(G / a), rtol=1e-14)
    # The identity T = t sqrt(2g/a) does not hold for other aspect ratios.
    assert martin_moyce.dimensionless_time(0.1, a, 4.0, G) != pytest.approx(0.1 * math.sqrt(2 * G / a))


# --------------------------------------------------------------------------- hydrostatic

def test_hydrostatic_pressure():
    rho0, g, H = 1000.0, 1.0, 0.9
    y = np.array([0.0, 0.45, 0.9, 1.0])
    np.testing.assert_allclose(hydrostatic.pressure(y, rho0, g, H), [900.0, 450.0, 0.0, 0.0])
    dy = 1e-4
    dpdy = (hydrostatic.pressure(0.5 + dy, rho0, g, H) - hydrostatic.pressure(0.5 - dy, rho0, g, H)) / (2 * dy)
    assert dpdy == pytest.approx(-rho0 * g, rel=1e-9)


def test_hydrostatic_wall_force_is_integral_of_pressure():
    rho0, g, H = 997.0, 9.81, 0.6
    force, _ = quad(lambda y: hydrostatic.pressure(y, rho0, g, H), 0.0, H)
    assert hydrostatic.wall_force(rho0, g, H) == pytest.approx(force, rel=1e-12)
    assert hydrostatic.wall_force(rho0, g, H) == pytest.approx(0.5 * 997.0 * 9.81 * 0.36, rel=1e-14)


# --------------------------------------------------------------------------- Huppert, slope

# Worked numbers from the source notes (g = 9.81): A, nu, theta [deg], t, x_N, h_N.
HUPPERT_TABLE = [
    (1e-3, 1e-3, 10, 10, 0.33716, 0.004449),
    (1e-3, 1e-3, 10, 100, 0.72640, 0.002065),
    (1e-3, 1e-3, 10, 1000, 1.56497, 0.000958),
    (1e-3, 1e-2, 5, 10, 0.12437, 0.012061),
    (1e-3, 1e-2, 5, 100, 0.26795, 0.005598),
    (1e-3, 1e-2, 5, 1000, 0.57727, 0.002598),
]


@pytest.mark.parametrize("A, nu, deg, t, x_n, h_n", HUPPERT_TABLE)
def test_huppert_slope_table(A, nu, deg, t, x_n, h_n):
    th = math.radians(deg)
    assert huppert_slope.front_position(t, A, nu, th, G) == pytest.approx(x_n, abs=5e-6)
    assert huppert_slope.front_height(t, A, nu, th, G) == pytest.approx(h_n, abs=5e-7)


SLOPE = dict(area=2e-3, nu=5e-3, theta_rad=math.radians(7.0), g=G)


@pytest.mark.parametrize("t", [3.0, 50.0])
def test_huppert_slope_area_conservation(t):
    x_n = huppert_slope.front_position(t, **SLOPE)
    area, _ = quad(lambda x: huppert_slope.thickness(x, t, **SLOPE), 0.0, x_n, epsrel=1e-12)
    assert area == pytest.approx(SLOPE["area"], rel=1e-9)
    assert huppert_slope.thickness(1.01 * x_n, t, **SLOPE) == 0.0
    assert huppert_slope.thickness(-0.01, t, **SLOPE) == 0.0
    assert huppert_slope.thickness(x_n, t, **SLOPE) == pytest.approx(huppert_slope.front_height(t, **SLOPE))


def test_huppert_slope_solves_kinematic_wave_equation():
    # dh/dt + (g sin(theta)/nu) h^2 dh/dx = 0 inside the current.
    t = 20.0
    c = SLOPE["g"] * math.sin(SLOPE["theta_rad"]) / SLOPE["nu"]
    x = huppert_slope.front_position(t, **SLOPE) * np.array([0.2, 0.5, 0.8])
    dt, dx = 1e-4 * t, 1e-5 * x
    h = huppert_slope.thickness(x, t, **SLOPE)
    h_t = (huppert_slope.thickness(x, t + dt, **SLOPE) - huppert_slope.thickness(x, t - dt, **SLOPE)) / (2 * dt)
    h_x = (huppert_slope.thickness(x + dx, t, **SLOPE) - huppert_slope.thickness(x - dx, t, **SLOPE)) / (2 * dx)
    np.testing.assert_allclose(h_t, -c * h**2 * h_x, rtol=1e-6)


def test_huppert_slope_front_obeys_shock_condition():
    # Jump condition: dx_N/dt = [q]/[h] = g sin(theta) h_N^2 / (3 nu), h_N from area (3A/(2 x_N)).
    t, dt = 20.0, 1e-4
    speed = (huppert_slope.front_position(t + dt, **SLOPE) - huppert_slope.front_position(t - dt, **SLOPE)) / (2 * dt)
    h_n = huppert_slope.front_height(t, **SLOPE)
    assert speed == pytest.approx(SLOPE["g"] * math.sin(SLOPE["theta_rad"]) * h_n**2 / (3 * SLOPE["nu"]), rel=1e-7)


def test_huppert_slope_validity_numbers():
    t = 40.0
    v = huppert_slope.validity(t, **SLOPE)
    h_n = huppert_slope.front_height(t, **SLOPE)
    x_n = huppert_slope.front_position(t, **SLOPE)
    q_n = SLOPE["g"] * math.sin(SLOPE["theta_rad"]) * h_n**3 / (3 * SLOPE["nu"])
    assert v["reynolds"] == pytest.approx(q_n / SLOPE["nu"], rel=1e-12)
    assert v["reynolds"] == pytest.approx(SLOPE["area"] / (2 * SLOPE["nu"] * t), rel=1e-12)
    assert v["slope_ratio"] == pytest.approx(h_n / x_n / math.tan(SLOPE["theta_rad"]), rel=1e-12)


# --------------------------------------------------------------------------- Huppert, horizontal

FLAT = dict(area=1e-3, nu=2e-3, g=G)


def test_huppert_horizontal_eta_n():
    assert huppert_slope.ETA_N == pytest.approx(1.41124, abs=5e-6)


def test_huppert_horizontal_area_and_front():
    t = 30.0
    x_n = huppert_slope.horizontal_front_position(t, **FLAT)
    K = FLAT["g"] / (3 * FLAT["nu"])
    assert x_n == pytest.approx(1.41124 * (K * FLAT["area"] ** 3 * t) ** 0.2, rel=5e-6)
    area, _ = quad(lambda x: huppert_slope.horizontal_thickness(x, t, **FLAT), 0.0, x_n, epsrel=1e-12)
    assert area == pytest.approx(FLAT["area"], rel=1e-8)
    assert huppert_slope.horizontal_thickness(x_n, t, **FLAT) == 0.0


def test_huppert_horizontal_solves_lubrication_equation():
    # dh/dt = K d/dx (h^3 dh/dx), checked with central differences of the flux.
    t = 30.0
    K = FLAT["g"] / (3 * FLAT["nu"])
    x = huppert_slope.horizontal_front_position(t, **FLAT) * np.array([0.2, 0.5, 0.8])
    dt, dx = 1e-4 * t, 1e-4 * x

    def h(xx, tt):
        return huppert_slope.horizontal_thickness(xx, tt, **FLAT)

    def flux(xx):
        return h(xx, t) ** 3 * (h(xx + dx / 2, t) - h(xx - dx / 2, t)) / dx

    h_t = (h(x, t + dt) - h(x, t - dt)) / (2 * dt)
    rhs = K * (flux(x + dx / 2) - flux(x - dx / 2)) / dx
    np.testing.assert_allclose(h_t, rhs, rtol=1e-5)


# --------------------------------------------------------------------------- Neumann / Stefan

WATER_ICE = dict(T_w=-10.0, T_m=0.0, T_i=5.0, L=333.5e3, k_s=2.2, rho_s=917.0, c_s=2000.0,
                 k_l=0.606, rho_l=997.0, c_l=4179.0)


@pytest.fixture(scope="module")
def baseline():
    return neumann_stefan.NeumannFreezing(**WATER_ICE)


def test_neumann_derived_numbers(baseline):
    assert baseline.alpha_s == pytest.approx(1.199564e-6, rel=5e-7)
    assert baseline.alpha_l == pytest.approx(1.454471e-7, rel=5e-7)
    assert math.sqrt(baseline.alpha_s / baseline.alpha_l) == pytest.approx(2.871833, abs=5e-7)
    assert baseline.stefan_solid == pytest.approx(0.059970, abs=5e-7)
    assert baseline.stefan_liquid == pytest.approx(0.062654, abs=5e-7)


def test_neumann_lambda_and_front(baseline):
    assert baseline.lam == pytest.approx(0.1614441270, abs=5e-11)
    assert neumann_stefan.solve_lambda(**WATER_ICE) == baseline.lam
    s = baseline.front_position([1.0, 10.0, 100.0, 1000.0, 3600.0])
    np.testing.assert_allclose(s[:3], [3.536421e-4, 1.118314e-3, 3.536421e-3], rtol=4.5e-7)
    np.testing.assert_allclose(s[3:] * 1e3, [11.183, 21.219], atol=5e-4)


@pytest.mark.parametrize("change, lam", [(dict(k_s=2.14), 0.161364), (dict(k_s=2.30), 0.161570),
                                         (dict(rho_s=997.0), 0.161981)])
def test_neumann_sensitivity_cases(change, lam):
    assert neumann_stefan.NeumannFreezing(**{**WATER_ICE, **change}).lam == pytest.approx(lam, abs=5e-7)


def test_neumann_profile_table(baseline):
    s_mm = baseline.front_position(100.0) * 1e3
    x_mm = np.array([0, 0.5, 1, 2, 3, s_mm, 5, 7.5, 10, 15, 20])
    expected = [-10.0, -8.574094, -7.149674, -4.311200, -1.496281, 0.0,
                1.544106, 3.395051, 4.377714, 4.947105, 4.997962]
    np.testing.assert_allclose(baseline.temperature(x_mm * 1e-3, 100.0), expected, rtol=0, atol=6e-7)


def test_neumann_one_phase():
    one = neumann_stefan.NeumannFreezing(**{**WATER_ICE, "T_i": 0.0})
    assert one.lam == pytest.approx(0.1714697041, abs=5e-11)
    lam = neumann_stefan.solve_lambda_one_phase(one.stefan_solid)
    assert lam == pytest.approx(one.lam, rel=1e-13)
    assert lam * math.sqrt(math.pi) * math.exp(lam**2) * math.erf(lam) == pytest.approx(0.05997001, abs=5e-9)
    assert neumann_stefan.solve_lambda_one_phase(1e-4) == pytest.approx(math.sqrt(1e-4 / 2), rel=1e-4)


@pytest.mark.parametrize("t", [10.0, 500.0])
def test_neumann_stefan_condition_by_finite_differences(baseline, t):
    p = baseline
    s = p.front_position(t)
    h = 1e-4 * s
    T = p.temperature
    s_minus = np.nextafter(s, 0.0)
    assert T(s_minus, t) == pytest.approx(p.T_m, abs=1e-12)
    assert T(s, t) == pytest.approx(p.T_m, abs=1e-12)
    # second-order one-sided differences from each side of the interface
    dTs = (3 * T(s_minus, t) - 4 * T(s - h, t) + T(s - 2 * h, t)) / (2 * h)
    dTl = (-3 * T(s, t) + 4 * T(s + h, t) - T(s + 2 * h, t)) / (2 * h)
    dt = 1e-5 * t
    ds_dt = (p.front_position(t + dt) - p.front_position(t - dt)) / (2 * dt)
    assert p.rho_s * p.L * ds_dt == pytest.approx(p.k_s * dTs - p.k_l * dTl, rel=1e-6)


def _heat_residual(T, x, t, alpha):
    dx, dt = 1e-3 * x, 1e-4 * t
    T_t = (T(x, t + dt) - T(x, t - dt)) / (2 * dt)
    T_xx = (T(x + dx, t) - 2 * T(x, t) + T(x - dx, t)) / dx**2
    return T_t, alpha * T_xx


def test_neumann_profiles_solve_heat_equation(baseline):
    t = 100.0
    s = baseline.front_position(t)
    for x, alpha in ((0.5 * s, baseline.alpha_s), (1.5 * s, baseline.alpha_l)):
        lhs, rhs = _heat_residual(baseline.temperature, x, t, alpha)
        assert lhs == pytest.approx(rhs, rel=1e-4)


def test_neumann_rejects_melting_setup():
    with pytest.raises(ValueError):
        neumann_stefan.NeumannFreezing(**{**WATER_ICE, "T_w": 5.0})


def test_erfc_conduction():
    alpha, T_w, T_i = 1.4e-7, 20.0, 80.0

    def T(x, t):
        return neumann_stefan.erfc_conduction(x, t, T_w, T_i, alpha)

    assert T(0.0, 5.0) == T_w
    assert T(1.0, 5.0) == pytest.approx(T_i)
    for x in (1e-4, 5e-4, 2e-3):
        lhs, rhs = _heat_residual(T, x, 10.0, alpha)
        assert lhs == pytest.approx(rhs, rel=1e-4)


@pytest.mark.parametrize("angle_deg", [30.0, 60.0, 90.0, 120.0, 150.0])
def test_sessile_cap_geometry_round_trips_a_circular_segment(angle_deg):
    """A circle of radius R cut by a line: base half-width R sin(theta), height
    R (1 - cos(theta)) for the contact angle theta; the formulas give R and theta back."""
    from sphbench.reference_data import sessile_cap
    R, th = 3.0e-3, math.radians(angle_deg)
    a, h = R * math.sin(th), R * (1.0 - math.cos(th))
    assert sessile_cap.cap_radius(a, h) == pytest.approx(R, rel=1e-12)
    assert sessile_cap.contact_angle_deg(a, h) == pytest.approx(angle_deg, rel=1e-9)
