"""The slope case, short and coarse: the release moves down the plate, nothing
crosses the plate, the tilt is the case's angle, and the metric module's
Huppert comparison is the formula of reference_data (independently evaluated)."""
import math

import numpy as np
import pytest

from sphbench.cases import load_case
from sphbench.metrics.slope import front_series
from sphbench.runner import run_one
from sphbench.scene_builder import build_scene


@pytest.fixture(scope="module")
def short_slope(tmp_path_factory):
    # d = 1 mm (10 across the block), t = 0.2 s
    case = load_case("slope", ["time.end=0.2", "metrics.fit_window=[0.1,0.2]"])
    run = case.runs({"resolution": 10, "theta_deg": 19.5, "paper_dt": 0})[0]
    return run_one(run, out_dir=tmp_path_factory.mktemp("runs"), progress=False)


def test_gravity_is_tilted_by_the_plate_angle():
    run = load_case("slope").runs({"theta_deg": 26.3, "paper_dt": 0, "resolution": 10})[0]
    gx, gy = build_scene(run).gravity
    assert math.degrees(math.atan2(gx, -gy)) == pytest.approx(26.3)
    assert math.hypot(gx, gy) == pytest.approx(9.8)


def test_short_slope_front_moves_downslope_and_nothing_crosses_the_plate(short_slope):
    ds = short_slope.dataset
    assert ds.attrs["status"] == "ok"
    t, xf = front_series(ds)
    # starts at the block's end (50 mm + half a spacing) and advances monotonically
    assert xf[0] == pytest.approx(0.050, abs=1e-3)
    assert np.all(np.diff(xf) > 0)
    assert xf[-1] > 0.08
    assert float(ds["wall_crossings"]) == 0
    fluid = ds["kind"].values == "fluid"
    # the plate is y = 0 (the fluid starts d/2 above it): no fluid particle below it
    assert ds["y"].values[:, fluid].min() > 0.0


def test_huppert_metric_is_reference_formula(short_slope):
    ds = short_slope.dataset
    t, xf = front_series(ds)
    A = np.count_nonzero(ds["kind"].values == "fluid") * float(ds.attrs["spacing_m"]) ** 2
    xn = (9 * A ** 2 * 9.8 * math.sin(math.radians(19.5)) / (4 * 98.0e-6) * t[-1]) ** (1 / 3)
    assert float(ds["huppert_rel_dev_final"]) == pytest.approx((xf[-1] - xn) / xn, rel=1e-9)


def test_the_navier_stokes_gate_holds_at_its_point_only_and_can_fail():
    """The gates on the deviation from the interFoam front apply at d = 0.5 mm and the guard's
    dt (the default matrix's points) at 19.5 and 26.3 degrees, each with its own bound, and
    nowhere else; at 19.5 they fail on the lead of the coarser d = 1 mm run (+33.5 %) as they
    would on a 0.5 mm front that far ahead."""
    from sphbench.cases import load_case
    from sphbench.runner import evaluate_gates

    case = load_case("slope")
    runs = {r.parameters["theta_deg"]: r for r in case.runs({"paper_dt": 0})}
    def ns_gates(run, value):
        return [g for g in evaluate_gates(case, {"ns_rel_dev_final": value}, run) if g["metric"] == "ns_rel_dev_final"]
    assert [g["passed"] for g in ns_gates(runs[19.5], 0.226)] == [True, True]
    assert not all(g["passed"] for g in ns_gates(runs[19.5], 0.335))
    assert not all(g["passed"] for g in ns_gates(runs[19.5], -0.01))
    # at 26.3 degrees the gates of that point hold the run at 3d2baff and fail beyond it
    assert [g["passed"] for g in ns_gates(runs[26.3], 0.2379)] == [True, True]
    assert not all(g["passed"] for g in ns_gates(runs[26.3], 0.30))
    assert not all(g["passed"] for g in ns_gates(runs[26.3], -0.01))
    assert ns_gates(runs[12.7], float("nan")) == []


def test_the_navier_stokes_reference_is_the_finest_mesh_of_the_settled_family():
    """SPH is compared with the finest mesh of interFoam's near-square family at its smallest
    time step; the family's two finest meshes agree within 0.5 % at 2.5 s (the elongated family
    drifts with its trapped air)."""
    from sphbench.metrics import slope as slope_metrics
    from sphbench.reference_data import interfoam_slope as ns

    assert slope_metrics.NS_MESH == ns.REFERENCE_RUN == ns.FAMILIES[ns.REFERENCE_FAMILY][-1] + "_quarterdt"
    _, tab, _ = ns.load_convergence()
    L = tab.loc[tab["family"] == ns.REFERENCE_FAMILY, "L_end"].to_numpy()
    assert abs(L[-1] - L[-2]) / L[-1] < 0.005
    t, L_ns = slope_metrics.ns_front(
        {"theta": math.radians(ns.THETA_DEG), "g": ns.G, "nu": ns.NU_OIL, "rho": ns.RHO_OIL, "exit_x": ns.BLOCK_B},
        {"size": [ns.BLOCK_B, ns.BLOCK_H]})
    L_ref = float(tab.loc[tab["mesh"] == ns.REFERENCE_RUN, "L_end"].iloc[0])
    assert L_ns[-1] == pytest.approx(L_ref) and t[-1] == pytest.approx(2.5)
    # the other angles with a reference read their own run; an angle without one has none
    flow = {"g": ns.G, "nu": ns.NU_OIL, "rho": ns.RHO_OIL, "exit_x": ns.BLOCK_B}
    block = {"size": [ns.BLOCK_B, ns.BLOCK_H]}
    for theta in ns.OTHER_ANGLES:
        _, L_th = slope_metrics.ns_front({**flow, "theta": math.radians(theta)}, block)
        L_ref = float(tab.loc[tab["mesh"] == ns.REFERENCE_RUNS[theta], "L_end"].iloc[0])
        assert L_th[-1] == pytest.approx(L_ref) and L_ref != pytest.approx(L[-1], rel=1e-3)
    assert slope_metrics.ns_front({**flow, "theta": math.radians(12.7)}, block) is None
