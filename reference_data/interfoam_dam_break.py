"""A Navier-Stokes (VOF) run of sphbench's dam break (benchmarks/cases/dam_break.toml) as a check
of the reference method against an experiment: the Martin & Moyce (1952) column, n^2 = 2,
a = 2.25 in, computed with OpenFOAM's two-phase solver ``interFoam`` (Debian's package, v1912)
on meshes of square cells refined by 2, its surge front Z(T) beside the experiment's.

What it found (the headers hold the numbers): on a/10, a/20, a/40 the front deviates from
Martin & Moyce's Fig. 3 by 7.7, 9.0, 9.5 % RMS, leading the data (no gate here); a/20 and a/40
agree within 1.2 %; halving the Courant numbers (``_halfdt``) moves the front by 1.3 % and 0.8 %
and gives 9.4 and 9.7 %: the converged front leads the data by about 10 % RMS, about as far as
the SPH runs (the experiment's time origin dominates: 3.6 % with the +0.175 shift).

The same pipeline as :mod:`interfoam_slope` (whose helpers it reuses): every dictionary is
generated here, the case runs serially (blockMesh, setFields, interFoam; restarting from the last
written time if the case exists), the front is extracted from the written alpha fields and stored
under ``reference_data/`` as ``interfoam_dam_break_<mesh>_front.csv`` (``# key: value`` header
lines, then a CSV table).  :func:`load_front` and :func:`rms_rel_dev` read stored data only: no
OpenFOAM is needed to use the result.

Set-up (the case's): a water column of width a = 0.05715 m and height n^2 a = 2a against the back
wall x = 0 of a tank 16a long; the domain is 3a high (the SPH tank's 1.5 n^2 a) and open at the
top.  Gravity -9.81 m/s2 in y.  Walls (floor y = 0, back wall x = 0, far wall x = 16a): no-slip,
p_rgh fixedFluxPressure, alpha.water zeroGradient (interFoam's neutral wall, a 90-degree contact
angle, no contact-angle model).  Top: open atmosphere, p_rgh totalPressure p0 = 0, U
pressureInletOutletVelocity, alpha.water inletOutlet.  One cell thick, empty front and back.
Water: the case's (benchmarks/materials.toml [water]: rho 997 kg/m3, nu 0.867e-6 m2/s,
sigma 72e-3 N/m: the experiment had surface tension, so it is on here, although the SPH case has
none); air: rho 1.2 kg/m3, nu 1.5e-5 m2/s (no air in the SPH case).  Laminar (no turbulence model).

Front.  In the floor's cell row, i is the last cell with alpha >= 0.5; x_front is where alpha,
interpolated linearly between the centres of i and i + 1, crosses 0.5 (a column ending on a face,
alpha 1 then 0, gives that face).  Z = x_front / a, T = n t sqrt(g/a) (Martin & Moyce's
variables).  The files also carry the tip (the farthest cell face with alpha >= 0.5 in any row:
differs from the floor front if the nose lifts off) and the water area (VOF conservation).

Metric: ``front_rms_rel_dev`` exactly as sphbench.metrics.dam_break defines it: the run's Z(T)
interpolated linearly at the experiment's T points inside the run's time range,
sqrt(mean(((Z_sim - Z_exp)/Z_exp)^2)), no time shift (:func:`rms_rel_dev`).

Usage (from the repository root, with the venv's python):
    python reference_data/interfoam_dam_break.py run d20      # writes and runs /tmp/foam_dam_break/d20
    python reference_data/interfoam_dam_break.py extract d20  # writes reference_data/interfoam_dam_break_d20_front.csv
"""
from __future__ import annotations

import datetime as _dt
import math
import os
import sys
from pathlib import Path

import numpy as np
import pandas as pd

try:   # as sphbench.reference_data.interfoam_dam_break
    from . import interfoam_slope as _ifs
except ImportError:   # run or loaded by file path
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import interfoam_slope as _ifs

HERE = Path(__file__).resolve().parent
RUN_ROOT = Path(os.environ.get("FOAM_DAM_BREAK_ROOT", "/tmp/foam_dam_break"))

# the case (benchmarks/cases/dam_break.toml; water from benchmarks/materials.toml)
A = 0.05715                 # column width [m] (2.25 in)
N2 = 2.0                    # column height / width
G = 9.81
LENGTH = 16 * A             # tank length
HEIGHT = 1.5 * N2 * A       # tank height (3a), open at the top here
DEPTH = A / 40              # one cell thick (2D); any value
RHO_WATER, NU_WATER, SIGMA = 997.0, 0.867e-6, 72.0e-3
RHO_AIR, NU_AIR = 1.2, 1.5e-5
END_TIME = 0.51             # s: T = 9.45, past the last data point (9.24)
T_SCALE = math.sqrt(N2) * math.sqrt(G / A)     # T = T_SCALE t
WRITE_DT_T = 0.05           # output every 0.05 in T
WRITE_INTERVAL = WRITE_DT_T / T_SCALE          # 2.70e-3 s
MAX_CO, MAX_ALPHA_CO = 0.5, 0.5
TIME_SHIFT = 0.175          # the case's [metrics] time_shift (a metric beside the unshifted one)

#: meshes: square cells of a / N
MESHES = {"d10": 10, "d20": 20, "d40": 40}
#: the pair refined by 2 that the report draws (the finest is the report's line)
PAIR = ("d20", "d40")
FINEST = PAIR[-1]

SCHEMES = _ifs.SCHEMES
TOLERANCES = _ifs.TOLERANCES


#: diagnostic runs (not drawn): <mesh>_halfdt = that mesh with maxCo and maxAlphaCo halved (the time-step check)
DIAGNOSTIC_RUNS = ("d20_halfdt", "d40_halfdt")


def mesh_spec(name: str) -> dict:
    base, _, variant = name.partition("_")
    if variant not in ("", "halfdt"):
        raise ValueError(f"unknown run {name!r}")
    n = MESHES[base]
    nx, ny = int(round(LENGTH / A * n)), int(round(HEIGHT / A * n))
    return {"name": name, "mesh": base, "per_a": n, "nx": nx, "ny": ny, "cells": nx * ny, "dx": A / n,
            "dt_factor": 0.5 if variant == "halfdt" else 1.0}


def capillary_dt(dx: float) -> float:
    """Brackbill, Kothe & Zemach (1992)'s explicit surface-tension limit."""
    return math.sqrt((RHO_WATER + RHO_AIR) * dx ** 3 / (4.0 * math.pi * SIGMA))


def _dictionaries(spec: dict) -> dict[str, str]:
    """Every dictionary of the case: the slope's (same solver settings) with this geometry,
    gravity, fluids, column and output times."""
    h = _ifs._header
    nx, ny = spec["nx"], spec["ny"]
    verts = [(0, 0, 0), (LENGTH, 0, 0), (LENGTH, HEIGHT, 0), (0, HEIGHT, 0),
             (0, 0, DEPTH), (LENGTH, 0, DEPTH), (LENGTH, HEIGHT, DEPTH), (0, HEIGHT, DEPTH)]
    bm = h("dictionary", "blockMeshDict", "system") + "convertToMeters 1;\n\nvertices\n(\n"
    bm += "".join(f"    ({x:.9g} {y:.9g} {z:.9g})\n" for x, y, z in verts)
    bm += f");\n\nblocks\n(\n    hex (0 1 2 3 4 5 6 7) ({nx} {ny} 1) simpleGrading (1 1 1)\n);\n\nedges\n(\n);\n\n"
    bm += ("boundary\n(\n"
           "    floor\n    {\n        type wall;\n        faces ( (0 1 5 4) );\n    }\n"
           "    backWall\n    {\n        type wall;\n        faces ( (0 4 7 3) );\n    }\n"
           "    farWall\n    {\n        type wall;\n        faces ( (1 2 6 5) );\n    }\n"
           "    atmosphere\n    {\n        type patch;\n        faces ( (3 7 6 2) );\n    }\n"
           "    frontAndBack\n    {\n        type empty;\n        faces ( (0 3 2 1) (4 5 6 7) );\n    }\n"
           ");\n\nmergePatchPairs\n(\n);\n")
    d = {"system/blockMeshDict": bm}
    d.update(_ifs.boundary_fields(("floor", "backWall", "farWall")))
    d["constant/g"] = (h("uniformDimensionedVectorField", "g", "constant")
                       + f"dimensions      [0 1 -2 0 0 0 0];\nvalue           (0 {-G:g} 0);\n")
    d["constant/transportProperties"] = (
        h("dictionary", "transportProperties", "constant") + "phases (water air);\n\n"
        + f"water\n{{\n    transportModel  Newtonian;\n    nu              {NU_WATER:g};\n    rho             {RHO_WATER:g};\n}}\n\n"
        + f"air\n{{\n    transportModel  Newtonian;\n    nu              {NU_AIR:g};\n    rho             {RHO_AIR:g};\n}}\n\n"
        + f"sigma           {SIGMA:g};\n")
    d["constant/turbulenceProperties"] = h("dictionary", "turbulenceProperties", "constant") + "simulationType  laminar;\n"
    d["system/controlDict"] = (
        h("dictionary", "controlDict", "system")
        + "application     interFoam;\nstartFrom       latestTime;\nstartTime       0;\n"
        + f"stopAt          endTime;\nendTime         {END_TIME:g};\ndeltaT          1e-05;\n"
        + f"writeControl    adjustableRunTime;\nwriteInterval   {WRITE_INTERVAL:.9g};\npurgeWrite      0;\n"
        + "writeFormat     ascii;\nwritePrecision  8;\nwriteCompression off;\ntimeFormat      general;\n"
        + "timePrecision   8;\nrunTimeModifiable no;\nadjustTimeStep  yes;\n"
        + f"maxCo           {MAX_CO * spec['dt_factor']:g};\nmaxAlphaCo      {MAX_ALPHA_CO * spec['dt_factor']:g};\n"
        + f"maxDeltaT       {capillary_dt(spec['dx']):.6g};\n")
    # the solver settings are the slope reference's
    slope = _ifs._dictionaries(_ifs.mesh_spec("a1"))
    d["system/fvSchemes"] = slope["system/fvSchemes"]
    d["system/fvSolution"] = slope["system/fvSolution"]
    d["system/setFieldsDict"] = (
        h("dictionary", "setFieldsDict", "system")
        + "defaultFieldValues\n(\n    volScalarFieldValue alpha.water 0\n);\n\nregions\n(\n    boxToCell\n    {\n"
        + f"        box (-1 -1 -1) ({A:.9g} {N2 * A:.9g} 1);\n"
        + "        fieldValues\n        (\n            volScalarFieldValue alpha.water 1\n        );\n    }\n);\n")
    return d


def write_case(name: str, root: Path = RUN_ROOT) -> Path:
    case = root / name
    if (case / "constant" / "polyMesh" / "owner").exists():
        return case
    return _ifs.write_dictionaries(case, _dictionaries(mesh_spec(name)))


def run_case(name: str, root: Path = RUN_ROOT) -> Path:
    """Write (if needed) and run serially on one core; wall time appended to wall_times.txt."""
    return _ifs.run_interfoam(write_case(name, root))


# ----------------------------------------------------------------------------- extraction

def _floor_front(xc: np.ndarray, alpha: np.ndarray) -> tuple[float, float]:
    """(front, contiguous front) of one row of cells (centres xc, uniform spacing): the 0.5
    crossing of alpha after the last cell with alpha >= 0.5, and after the last cell of the
    run of such cells from the back wall."""
    dx = float(xc[1] - xc[0])

    def crossing(i):
        if i < 0:
            return float("nan")
        if i + 1 >= len(xc):
            return float(xc[i] + 0.5 * dx)
        a0, a1 = alpha[i], alpha[i + 1]
        return float(xc[i] + dx * (a0 - 0.5) / (a0 - a1))

    wet = alpha >= 0.5
    idx = np.flatnonzero(wet)
    last = int(idx[-1]) if len(idx) else -1
    dry = np.flatnonzero(~wet)
    contig = (int(dry[0]) - 1) if len(dry) else len(xc) - 1
    return crossing(last), crossing(contig)


def rms_rel_dev(T_sim, Z_sim, T_exp, Z_exp, shift: float = 0.0) -> tuple[float, float, float, int]:
    """sphbench.metrics.dam_break's front metrics of one front: (front_rms_rel_dev,
    front_max_rel_dev, front_mean_rel_dev, front_points_compared), Z_sim(T_sim + shift)
    interpolated linearly at the experiment's T inside the run's range."""
    T_sim = np.asarray(T_sim, float) + shift
    T_exp, Z_exp = np.asarray(T_exp, float), np.asarray(Z_exp, float)
    covered = (T_exp >= T_sim[0]) & (T_exp <= T_sim[-1])
    rel = (np.interp(T_exp[covered], T_sim, np.asarray(Z_sim, float)) - Z_exp[covered]) / Z_exp[covered]
    return float(np.sqrt(np.mean(rel ** 2))), float(np.max(np.abs(rel))), float(np.mean(rel)), int(covered.sum())


def load_experiment(dataset: str = "figure3") -> pd.DataFrame:
    """Martin & Moyce's T, Z (the files martin_moyce.load_front reads), without xarray."""
    name = {"figure3": "martin_moyce_1952_n2_2.csv", "stations": "martin_moyce_1952_n2_2_stations.csv"}[dataset]
    return pd.read_csv(HERE / name, comment="#")


def extract(name: str, root: Path = RUN_ROOT, out_dir: Path = HERE) -> None:
    case = root / name
    spec = mesh_spec(name)
    c = _ifs._internal_field(case / "0" / "C", spec["cells"])
    v = _ifs._internal_field(case / "0" / "V", spec["cells"])
    dx = spec["dx"]
    ix = np.floor(c[:, 0] / dx + 1e-9).astype(int)
    iy = np.floor(c[:, 1] / dx + 1e-9).astype(int)
    bottom = np.flatnonzero(iy == 0)
    bottom = bottom[np.argsort(ix[bottom])]
    xc = c[bottom, 0]
    back = np.flatnonzero(ix == 0)
    rows = []
    for tname in _ifs._times(case):
        t = float(tname)
        a = _ifs._internal_field(case / tname / "alpha.water", spec["cells"])
        xf, xcont = _floor_front(xc, a[bottom])
        wet = a >= 0.5
        tip = float((ix[wet].max() + 1) * dx) if wet.any() else float("nan")
        rows.append({"t": t, "T": t * T_SCALE, "x_front": xf, "Z": xf / A, "Z_contiguous": xcont / A,
                     "Z_tip": tip / A, "H_back": float(np.sum(a[back]) * dx / (N2 * A)),
                     "water_area": float(np.sum(a * v) / DEPTH), "alpha_min": float(a.min()), "alpha_max": float(a.max())})
    front = pd.DataFrame(rows)
    st = _ifs._log_stats(case)
    exp = load_experiment("figure3")
    m = rms_rel_dev(front["T"], front["Z"], exp["T"], exp["Z"])
    ms = rms_rel_dev(front["T"], front["Z"], exp["T"], exp["Z"], shift=TIME_SHIFT)
    dtcap = capillary_dt(dx)
    head = {
        "title": f"interFoam run of sphbench's dam break (Martin & Moyce n^2 = 2, a = 2.25 in), mesh {name}: the surge front Z(T)",
        "code": f"OpenFOAM {st['version']} (Debian package openfoam {_ifs._dpkg_version()}), solver interFoam (VOF, MULES), serial, one core",
        "build": st["build"],
        "case": (f"benchmarks/cases/dam_break.toml: a water column {A:g} m wide, {N2 * A:g} m high (n^2 = {N2:g}) against the back wall, "
                 f"at rest at t = 0 (released instantly: no gate)"),
        "water": f"rho {RHO_WATER:g} kg/m3, nu {NU_WATER:g} m2/s, sigma {SIGMA:g} N/m (benchmarks/materials.toml [water]; the SPH case has no surface tension)",
        "air": f"rho {RHO_AIR:g} kg/m3, nu {NU_AIR:g} m2/s (no air in the SPH case); laminar",
        "gravity": f"(0, {-G:g}) m/s2",
        "domain": f"x 0..{LENGTH:.6g} m (16a), y 0..{HEIGHT:.6g} m (3a, the SPH tank's height), one cell thick (empty front and back)",
        "mesh": f"{name}{' (DIAGNOSTIC: maxCo and maxAlphaCo halved)' if spec['dt_factor'] < 1 else ''}: {spec['nx']} x {spec['ny']} = {spec['cells']} square cells of a/{spec['per_a']} = {dx * 1e3:.4g} mm; blockMesh, uniform",
        "boundaries": ("floor y = 0, back wall x = 0, far wall x = 16a: noSlip, p_rgh fixedFluxPressure; "
                       "top y = 3a: open atmosphere, p_rgh totalPressure p0 0, U pressureInletOutletVelocity, alpha inletOutlet (inlet 0)"),
        "contact_angle": "alpha.water zeroGradient on every wall: interFoam's neutral wall, a 90-degree contact angle (no contact-angle model, no hysteresis)",
        "schemes": "; ".join(f"{k} {v}" for k, v in SCHEMES.items()),
        "tolerances": "; ".join(f"{k}: {v}" for k, v in TOLERANCES.items()),
        "time_step": (f"adjustable, maxCo {MAX_CO * spec['dt_factor']:g}, maxAlphaCo {MAX_ALPHA_CO * spec['dt_factor']:g}, maxDeltaT {dtcap:.4g} s (the capillary limit "
                      f"sqrt((rho1+rho2) dx^3/(4 pi sigma))); dt used {st['dt'].min():.3g}..{st['dt'].max():.3g} s "
                      f"(mean {st['dt'].mean():.3g}); max Courant {st['co'].max():.3g}, max interface Courant {st['aco'].max():.3g}"),
        "steps": str(st["steps"]),
        "wall_time_s": f"{st['wall']:.0f}",
        "restarts": str(st["restarts"]),
        "cell_steps_per_s": f"{spec['cells'] * st['steps'] / st['wall']:.3g}" if st["wall"] else "?",
        "date": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "command": f"python reference_data/interfoam_dam_break.py run {name} && python reference_data/interfoam_dam_break.py extract {name}",
        "front_definition": ("in the floor's cell row, i = the last cell with alpha.water >= 0.5; x_front = where alpha, linear between the "
                             "centres of i and i+1, crosses 0.5; Z = x_front/a, T = n t sqrt(g/a) = t sqrt(2g/a); Z_contiguous: the same "
                             "after the run of such cells from the back wall; Z_tip: the far face of the farthest cell with alpha >= 0.5 in any row"),
        "front_rms_rel_dev": f"{m[0]:.6g}",
        "front_max_rel_dev": f"{m[1]:.6g}",
        "front_mean_rel_dev": f"{m[2]:.6g}",
        "front_points_compared": str(m[3]),
        "front_rms_rel_dev_shifted": f"{ms[0]:.6g}",
        "metric": ("sphbench.metrics.dam_break's, against martin_moyce_1952_n2_2.csv (figure3): Z(T) interpolated linearly at the "
                   f"experiment's T, RMS / max / mean of (Z - Z_exp)/Z_exp, no time shift; _shifted: T + {TIME_SHIFT:g} (the case's time_shift)"),
        "columns": ("t [s], T, x_front [m], Z, Z_contiguous, Z_tip, H_back (sum of alpha dy in the back-wall column / (n^2 a)), "
                    "water_area [m2] (sum alpha dV / depth; the column is 2a^2 = 6.532e-3), alpha_min, alpha_max"),
    }
    _ifs._write(out_dir / f"interfoam_dam_break_{name}_front.csv", head, front)


# ----------------------------------------------------------------------------- loader

def load_front(mesh: str = FINEST) -> tuple[dict, pd.DataFrame]:
    """(provenance header, table t, T, x_front, Z, Z_contiguous, Z_tip, H_back, water_area, ...) of one mesh."""
    return _ifs._read(HERE / f"interfoam_dam_break_{mesh}_front.csv")


if __name__ == "__main__":
    cmd = sys.argv[1]
    if cmd == "run":
        run_case(sys.argv[2])
    elif cmd == "write":
        write_case(sys.argv[2])
    elif cmd == "extract":
        extract(sys.argv[2])
    else:
        raise SystemExit(__doc__)
