"""The stored interFoam run of the dam break (reference_data/interfoam_dam_break.py and its data
files) against Martin & Moyce (1952): checks of the stored data only; no OpenFOAM run here."""
import importlib.util
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

# this checkout's module (the editable install may map sphbench.reference_data to another worktree)
_PATH = Path(__file__).resolve().parents[1] / "reference_data" / "interfoam_dam_break.py"
_spec = importlib.util.spec_from_file_location("interfoam_dam_break_under_test", _PATH)
idb = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(idb)

MESHES = list(idb.MESHES)
RUNS = MESHES + list(idb.DIAGNOSTIC_RUNS)
#: what reference_data/README.md and docs/benchmark_matrix.md state (front_rms_rel_dev against
#: Fig. 3, no time shift), to three decimals
DOCUMENTED_RMS = {"d10": 0.077, "d20": 0.090, "d40": 0.095, "d20_halfdt": 0.094, "d40_halfdt": 0.097}
#: the pair refined by 2 agree within this relative difference of Z at every output time
#: (measured: 1.19 % at T = 6.1; a/10 against a/20: 2.65 %)
PAIR_TOLERANCE = 0.015


def _experiment():
    exp = pd.read_csv(_PATH.parent / "martin_moyce_1952_n2_2.csv", comment="#")
    return exp["T"].to_numpy(), exp["Z"].to_numpy()


@pytest.mark.parametrize("mesh", RUNS)
def test_provenance_header(mesh):
    attrs, front = idb.load_front(mesh)
    for key in ("code", "build", "case", "water", "air", "mesh", "boundaries", "contact_angle", "schemes",
                "tolerances", "time_step", "steps", "wall_time_s", "date", "command", "front_definition",
                "front_rms_rel_dev", "metric"):
        assert attrs.get(key), key
    assert "v1912" in attrs["code"] and "interFoam" in attrs["code"]
    assert "90-degree" in attrs["contact_angle"]
    assert f"a/{idb.mesh_spec(mesh)['per_a']}" in attrs["mesh"]
    if mesh.endswith("_halfdt"):
        assert "DIAGNOSTIC" in attrs["mesh"] and "maxCo 0.25" in attrs["time_step"]
    assert int(attrs["steps"]) > 0 and float(attrs["wall_time_s"]) > 0


@pytest.mark.parametrize("mesh", RUNS)
def test_front_starts_at_the_column_and_is_monotonic(mesh):
    _, f = idb.load_front(mesh)
    assert f["t"].iloc[0] == 0.0 and f["Z"].iloc[0] == pytest.approx(1.0, abs=1e-9)
    assert np.all(np.diff(f["Z"]) > 0)                  # the front only advances
    assert np.all(np.diff(f["T"]) > 0)
    assert f["T"].iloc[-1] >= 9.24                      # past the last data point
    assert f["Z"].max() < 16.0 - 0.5                    # clear of the far wall (Z = 16)
    # T = n t sqrt(g/a), n^2 = 2: t sqrt(2 g / a)
    np.testing.assert_allclose(f["T"], f["t"] * math.sqrt(2 * 9.81 / 0.05715), rtol=1e-7)
    np.testing.assert_allclose(f["Z"], f["x_front"] / 0.05715, rtol=1e-7)
    # output every 0.05 in T
    np.testing.assert_allclose(np.diff(f["T"]), 0.05, atol=1e-5)


@pytest.mark.parametrize("mesh", RUNS)
def test_water_area_conserved(mesh):
    """The column's 2a^2 of water, kept by MULES to 2e-6 at every output time."""
    _, f = idb.load_front(mesh)
    np.testing.assert_allclose(f["water_area"], 2 * 0.05715 ** 2, rtol=1e-5)
    # the nose stays on the floor: the floor front and the tip (the far face of the farthest
    # wet cell in any row) within two cells (measured 0.5, 1.3 and 1.5 cells on a/10, a/20, a/40)
    assert np.max(np.abs(f["Z_tip"] - f["Z"])) < 2.0 / idb.mesh_spec(mesh)["per_a"]


def test_the_two_meshes_agree():
    """a/20 and a/40 agree within 1.5 % of Z at every output time; a/10 to a/20 differ more
    (the difference halves roughly: first order)."""
    fr = {m: idb.load_front(m)[1] for m in MESHES}
    coarse, fine = idb.PAIR
    assert idb.MESHES[fine] == 2 * idb.MESHES[coarse]
    Tf = fr[fine]["T"].to_numpy()
    rel = {}
    for m in MESHES:
        Zm = np.interp(Tf, fr[m]["T"], fr[m]["Z"])
        rel[m] = np.max(np.abs(Zm - fr[fine]["Z"]) / fr[fine]["Z"])
    assert rel[coarse] < PAIR_TOLERANCE
    d12 = np.max(np.abs(np.interp(Tf, fr["d10"]["T"], fr["d10"]["Z"]) - np.interp(Tf, fr["d20"]["T"], fr["d20"]["Z"]))
                 / fr[fine]["Z"])
    assert rel[coarse] < 0.6 * d12


@pytest.mark.parametrize("mesh", ["d20", "d40"])
def test_the_time_step_check(mesh):
    """Halving maxCo and maxAlphaCo (0.5 to 0.25) moves the front by at most 1.5 % (measured
    1.31 % on a/20, 0.77 % on a/40, both at the end, T = 9.45), faster: the time step is as
    large an error as the mesh at Courant 0.5; on halved steps a/20 and a/40 agree within 0.8 %."""
    f = idb.load_front(mesh)[1]
    h = idb.load_front(f"{mesh}_halfdt")[1]
    np.testing.assert_allclose(f["T"], h["T"], rtol=1e-6)
    rel = np.abs(f["Z"] - h["Z"]) / h["Z"]
    assert rel.max() < 0.015
    assert h["Z"].iloc[-1] > f["Z"].iloc[-1]
    h20, h40 = idb.load_front("d20_halfdt")[1], idb.load_front("d40_halfdt")[1]
    assert np.max(np.abs(h20["Z"] - h40["Z"]) / h40["Z"]) < 0.008


def _rms_by_hand(T, Z, Te, Ze, shift=0.0):
    """The RMS relative deviation recomputed here: for each experimental point inside the run's
    range, the bracketing output times by a search and a straight line between them."""
    T = np.asarray(T) + shift
    rels = []
    for te, ze in zip(Te, Ze):
        if te < T[0] or te > T[-1]:
            continue
        k = min(int(np.searchsorted(T, te, side="right")), len(T) - 1)
        w = (te - T[k - 1]) / (T[k] - T[k - 1])
        z = Z[k - 1] + w * (Z[k] - Z[k - 1])
        rels.append((z - ze) / ze)
    rels = np.array(rels)
    return math.sqrt(float(np.mean(rels ** 2))), len(rels), float(np.mean(rels))


@pytest.mark.parametrize("mesh", RUNS)
def test_rms_deviation_against_martin_moyce(mesh):
    attrs, f = idb.load_front(mesh)
    Te, Ze = _experiment()
    rms, n, mean = _rms_by_hand(f["T"].to_numpy(), f["Z"].to_numpy(), Te, Ze)
    assert n == 15 == int(attrs["front_points_compared"])
    assert rms == pytest.approx(float(attrs["front_rms_rel_dev"]), rel=1e-5)
    assert mean == pytest.approx(float(attrs["front_mean_rel_dev"]), rel=1e-5)
    assert mean > 0                                     # the computed front leads the data
    assert round(rms, 3) == DOCUMENTED_RMS[mesh]
    rms_s, _, _ = _rms_by_hand(f["T"].to_numpy(), f["Z"].to_numpy(), Te, Ze, shift=idb.TIME_SHIFT)
    assert rms_s == pytest.approx(float(attrs["front_rms_rel_dev_shifted"]), rel=1e-5)
    # the module's metric is sphbench's (the same function of the same numbers)
    assert idb.rms_rel_dev(f["T"], f["Z"], Te, Ze)[0] == pytest.approx(rms, rel=1e-12)


def test_module_metric_is_sphbench_metric():
    from sphbench.metrics.dam_break import compare

    _, f = idb.load_front(idb.FINEST)
    Te, Ze = _experiment()
    rel, n = compare(f["T"].to_numpy(), f["Z"].to_numpy(), Te, Ze)
    rms, mx, mean, n2 = idb.rms_rel_dev(f["T"], f["Z"], Te, Ze)
    assert n == n2
    assert rms == pytest.approx(math.sqrt(float(np.mean(rel ** 2))), rel=1e-12)
    assert mx == pytest.approx(float(np.max(np.abs(rel))), rel=1e-12)
