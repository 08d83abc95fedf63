"""The stored interFoam reference of the slope flow (reference_data/interfoam_slope.py and its
data files): checks of the data only; no OpenFOAM run here."""
import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

# this checkout's module (the editable install may map sphbench.reference_data to another worktree)
_PATH = Path(__file__).resolve().parents[1] / "reference_data" / "interfoam_slope.py"
_spec = importlib.util.spec_from_file_location("interfoam_slope_under_test", _PATH)
ifs = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(ifs)

FAMILY_MESHES = [m for fam in ifs.FAMILIES.values() for m in fam]
ANGLE_RUNS = [r for th in ifs.OTHER_ANGLES for r in ifs.angle_runs(th)]
RUNS = FAMILY_MESHES + [m for m in ifs.DIAGNOSTIC_RUNS + tuple(ANGLE_RUNS)
                        if (_PATH.parent / f"interfoam_slope_{m}_front.csv").exists()]
BLOCK_AREA = ifs.BLOCK_H * ifs.BLOCK_B      # 10 mm x 50 mm = 5e-4 m2


@pytest.mark.parametrize("mesh", RUNS)
def test_provenance_header(mesh):
    attrs, front = ifs.load_front(mesh)
    for key in ("code", "mesh", "schemes", "tolerances", "contact_angle", "air", "boundaries",
                "time_step", "wall_time_s", "steps", "date", "command", "front_definition"):
        assert attrs.get(key), key
    assert "v1912" in attrs["code"] and "interFoam" in attrs["code"]
    if mesh.endswith("_ca45"):
        assert attrs["contact_angle"].startswith("DIAGNOSTIC") and "theta0 45" in attrs["contact_angle"]
    else:
        assert "90-degree" in attrs["contact_angle"]
    assert float(attrs["wall_time_s"]) > 0 and int(attrs["steps"]) > 0
    assert list(front.columns[:3]) == ["t", "x_front", "L"]


@pytest.mark.parametrize("mesh", RUNS)
def test_oil_area_conserved_in_the_stored_profiles(mesh):
    """The integral of h(x) over the plate at each profile time is the block's 10 mm x 50 mm
    within 0.05 % (MULES keeps alpha's volume; the measured drift is below 2e-5), and so is the
    front file's alpha volume at every output time."""
    _, prof = ifs.load_profiles(mesh)
    dx = float(prof["x"].iloc[1] - prof["x"].iloc[0])
    cols = [c for c in prof.columns if c.startswith("h_")]
    assert cols == ["h_0.5", "h_1", "h_1.5", "h_2", "h_2.5"]
    for c in cols:
        assert abs(prof[c].sum() * dx / BLOCK_AREA - 1.0) < 5e-4, c
    _, front = ifs.load_front(mesh)
    assert np.all(np.abs(front["oil_area"] / BLOCK_AREA - 1.0) < 5e-4)


@pytest.mark.parametrize("mesh", RUNS)
def test_front_monotone_in_time_and_never_at_the_far_end(mesh):
    _, front = ifs.load_front(mesh)
    t, L = front["t"].to_numpy(), front["L"].to_numpy()
    assert t[0] == 0.0 and abs(t[-1] - 2.5) < 1e-9 and len(t) == 51
    assert abs(L[0]) < 1e-9
    assert np.all(np.diff(L) > 0)
    # the far wall at 0.45 m: the front stays 20 mm short of it and the last column holds no film
    assert front["x_front"].max() < ifs.LENGTH - 0.02
    assert front["h_far_end"].max() < 1e-3 * ifs.FRONT_THRESHOLD
    # no oil detached ahead of the current counts: the largest-x front is the connected one
    assert np.allclose(front["L"], front["L_connected"])
    assert front["ahead_area"].max() < 1e-3 * BLOCK_AREA


@pytest.mark.parametrize("mesh", RUNS)
def test_time_step_within_the_capillary_limit(mesh):
    attrs, _ = ifs.load_front(mesh)
    spec = ifs.mesh_spec(mesh)
    cap = ifs.capillary_dt(min(spec["dx"], spec["dy_film"]))
    assert float(attrs["dt_capillary_s"]) == pytest.approx(cap, rel=1e-5)
    # adjustableRunTime rounds the steps to the next output time to a whole number, which can
    # stretch a step past maxDeltaT: m2 runs 135 steps of 3.7037e-4 s per 0.05 s against a limit
    # of 3.6913e-4 s (+0.34 %); a2's last steps before some outputs reach 1.0655e-3 s against
    # 1.0440e-3 s (+2.1 %); inside the criterion's own O(1) constant, but stated
    assert float(attrs["dt_max_s"]) <= cap * 1.03
    # interFoam sets dt from the previous step's Courant number, so an accelerating flow overshoots:
    # a1 (1 mm cells) reached 0.558 (maxCo 0.5) in the collapse; the others stay below 0.5
    f = ifs.mesh_spec(mesh)["dt_factor"]
    assert float(attrs["max_courant"]) <= 1.15 * ifs.MAX_CO * f
    assert float(attrs["max_interface_courant"]) <= 1.15 * ifs.MAX_ALPHA_CO * f


@pytest.mark.parametrize("family", sorted(ifs.FAMILIES))
def test_meshes_refine_by_a_constant_ratio(family):
    specs = [ifs.mesh_spec(m) for m in ifs.FAMILIES[family]]
    for a, b in zip(specs, specs[1:]):
        assert a["dx"] / b["dx"] == pytest.approx(ifs.REFINEMENT_RATIO)
        assert a["dy_film"] / b["dy_film"] == pytest.approx(ifs.REFINEMENT_RATIO)
    # the block's edges x = 50 mm and y = 10 mm are cell faces on every mesh
    for s in specs:
        assert (ifs.BLOCK_B / s["dx"]) == pytest.approx(round(ifs.BLOCK_B / s["dx"]))


def _fronts(meshes):
    return [ifs.load_front(m)[1]["L"].to_numpy() for m in meshes]


def test_elongated_family_fronts_ordered_and_diverging():
    """Family m (cells on the plate 2.27 times longer than high): the finer the mesh, the
    shorter the front, at every output time from 0.5 s on, and the differences grow: no
    convergence, no extrapolation."""
    attrs, tab, rc = ifs.load_convergence("m")
    conv = tab[tab["family"] == "m"]
    assert list(conv["mesh"]) == list(ifs.FAMILIES["m"])
    fronts = _fronts(ifs.FAMILIES["m"])
    for m, f in zip(ifs.FAMILIES["m"], fronts):
        assert f[-1] == pytest.approx(float(conv.loc[conv["mesh"] == m, "L_end"].iloc[0]))
    late = slice(10, None)   # t >= 0.5 s
    assert np.all(fronts[0][late] > fronts[1][late])
    assert np.all(fronts[1][late] > fronts[2][late])
    assert not rc["converging"] and rc["order"] < 0 and math.isnan(rc["extrapolated"])


def test_trapped_air_on_the_plate_explains_the_elongated_family():
    """The stored diagnosis: the advancing front leaves air in the plate's cell row; the
    elongated cells keep more of it, and the more air, the further the front (the air
    lubricates the plate).  m1 refined along the plate only (m1x, square cells) and m1 with
    a wetting wall (m1_ca45) both trap less air and run shorter."""
    end = {m: ifs.load_front(m)[1].iloc[-1] for m in ("m1", "m2", "m3", "m1x", "m1_ca45")}
    air = {m: float(e["wall_air"]) for m, e in end.items()}
    L = {m: float(e["L"]) for m, e in end.items()}
    assert air["m1"] > air["m2"] > air["m3"] > 0
    assert air["m1x"] < 0.5 * air["m1"] and L["m1x"] < L["m3"] < L["m1"]
    assert air["m1_ca45"] < air["m1"] and L["m1_ca45"] < L["m1"]


@pytest.mark.parametrize("family", sorted(ifs.FAMILIES))
def test_richardson_recomputed_by_hand(family):
    """The loader's observed order and extrapolation of L(2.5 s), recomputed here; an
    extrapolation exists only if the differences shrink ((L1 - L2)/(L2 - L3) > 1)."""
    attrs, tab, rc = ifs.load_convergence(family)
    conv = tab[tab["family"] == family]
    assert list(conv["mesh"]) == list(ifs.FAMILIES[family])
    L1, L2, L3 = conv["L_end"]
    r = float(attrs["refinement_ratio"])
    assert r == 1.5
    ratio = (L1 - L2) / (L2 - L3)
    assert rc["ratio"] == pytest.approx(ratio, rel=1e-12)
    assert rc["converging"] == (ratio > 1.0) == (attrs[f"{family}_converging"] == "True")
    if ratio > 0:
        p = math.log(ratio) / math.log(r)
        assert rc["order"] == pytest.approx(p, rel=1e-12)
        assert float(attrs[f"{family}_observed_order"]) == pytest.approx(p, rel=1e-5)
    if ratio > 1.0:
        L_inf = L3 + (L3 - L2) / (r ** p - 1.0)
        assert rc["extrapolated"] == pytest.approx(L_inf, rel=1e-12)
        assert float(attrs[f"{family}_richardson_L_end_m"]) == pytest.approx(L_inf, rel=1e-5)
    else:
        assert math.isnan(rc["extrapolated"]) and attrs[f"{family}_richardson_L_end_m"] == "nan"


def test_richardson_on_an_exact_power_law():
    f = lambda h: 0.33 + 0.02 * h ** 1.7
    rc = ifs.richardson(f(1.5 ** 2), f(1.5), f(1.0), r=1.5)
    assert rc["converging"] and rc["order"] == pytest.approx(1.7)
    assert rc["extrapolated"] == pytest.approx(0.33)
    # growing differences: an (negative) order, no extrapolation
    g = lambda h: 0.33 - 0.02 * h ** -1.0
    rg = ifs.richardson(g(1.5 ** 2), g(1.5), g(1.0), r=1.5)
    assert not rg["converging"] and rg["order"] == pytest.approx(-1.0) and math.isnan(rg["extrapolated"])


def test_time_step_study_of_the_reference_mesh_recomputed_by_hand():
    """The reference mesh at dt, dt/2 and dt/4: the convergence file's observed order and
    extrapolation in dt, recomputed from the three front files; the reference run is the
    smallest dt, and the two finest meshes of the family at dt/2 agree as they do at dt."""
    attrs, _, _ = ifs.load_convergence()
    assert ifs.TIME_STEP_RUNS == (ifs.REFERENCE_MESH, ifs.REFERENCE_MESH + "_halfdt", ifs.REFERENCE_MESH + "_quarterdt")
    assert ifs.REFERENCE_RUN == ifs.TIME_STEP_RUNS[-1]
    factors = [ifs.mesh_spec(m)["dt_factor"] for m in ifs.TIME_STEP_RUNS]
    assert factors == [1.0, 0.5, 0.25]
    L1, L2, L3 = (float(ifs.load_front(m)[1]["L"].iloc[-1]) for m in ifs.TIME_STEP_RUNS)
    ratio = (L1 - L2) / (L2 - L3)
    assert attrs["time_step_runs"].split() == list(ifs.TIME_STEP_RUNS)
    assert (attrs["time_step_converging"] == "True") == (ratio > 1.0)
    if ratio > 1.0:
        p = math.log(ratio) / math.log(2.0)
        assert float(attrs["time_step_observed_order"]) == pytest.approx(p, rel=1e-5)
        assert float(attrs["time_step_richardson_L_end_m"]) == pytest.approx(L3 + (L3 - L2) / (2 ** p - 1), rel=1e-5)
    else:
        assert attrs["time_step_richardson_L_end_m"] == "nan"
    fam = ifs.FAMILIES[ifs.REFERENCE_FAMILY]
    half = [float(ifs.load_front(m + "_halfdt")[1]["L"].iloc[-1]) for m in fam[-2:]]
    assert abs(half[1] - half[0]) / half[1] < 0.005


@pytest.mark.parametrize("theta", ifs.OTHER_ANGLES)
def test_the_other_angles_time_step_study(theta):
    """At each other angle with a reference: the three runs exist, their gravity is that
    plate's, the convergence file's time-step numbers recompute from their fronts, and the
    reference run is the smallest dt; an angle without one has no reference."""
    runs = ifs.angle_runs(theta)
    assert ifs.reference_run(theta) == runs[-1] and ifs.REFERENCE_RUNS[theta] == runs[-1]
    for r in runs:
        attrs, _ = ifs.load_front(r)
        gx, gy = ifs.G * math.sin(math.radians(theta)), -ifs.G * math.cos(math.radians(theta))
        assert f"theta = {theta:g} deg: ({gx:.6g}, {gy:.6g})" in attrs["gravity"]
    attrs, tab, _ = ifs.load_convergence()
    key = f"theta{theta:g}_time_step"
    assert attrs[f"{key}_runs"].split() == list(runs)
    assert list(tab.loc[tab["family"] == f"theta{theta:g}", "mesh"]) == list(runs)
    L1, L2, L3 = (float(ifs.load_front(r)[1]["L"].iloc[-1]) for r in runs)
    ratio = (L1 - L2) / (L2 - L3)
    assert (attrs[f"{key}_converging"] == "True") == (ratio > 1.0)
    if ratio > 1.0:
        p = math.log(ratio) / math.log(2.0)
        assert float(attrs[f"{key}_observed_order"]) == pytest.approx(p, rel=1e-5)
        assert float(attrs[f"{key}_richardson_L_end_m"]) == pytest.approx(L3 + (L3 - L2) / (2 ** p - 1), rel=1e-5)
    else:
        assert attrs[f"{key}_richardson_L_end_m"] == "nan"
    assert ifs.reference_run(12.7) is None and ifs.reference_run(ifs.THETA_DEG) == ifs.REFERENCE_RUN
