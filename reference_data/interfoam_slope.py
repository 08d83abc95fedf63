"""An independent Navier-Stokes reference for the seed's slope flow (benchmarks/cases/slope.toml):
the 10 mm x 50 mm block of silicone oil KF-96-100cs released against the back wall of a plate
at 19.5 degrees, computed with OpenFOAM's two-phase VOF solver ``interFoam`` (Debian's package,
v1912), on two families of three meshes refined by a constant ratio of 1.5.

What it found (the data files and ``interfoam_slope_convergence.csv`` hold the numbers): the
advancing front, a moving contact line at 90 degrees on a no-slip plate at capillary numbers of
0.2-2, leaves air in the plate's cell row under the oil (``wall_air``: a few to 100 micrometres
as a layer), which lubricates the plate and lengthens the front.  How much depends on the wall
cells' shape and size and on the time step: on cells 2.27 times longer than high (family m) the
front shortens with refinement by growing steps (no convergence seen); on near-square cells
(family a, 1.14) it settles within 0.5 mm, oscillating (no observed order).  The two finest
meshes of the two families differ by 2.3 % (m3 319.4, a3 312.2 mm).  The time step matters more than
the mesh in family a: a3 at dt, dt/2 and dt/4 gives 312.2, 308.3 and 306.9 mm (order 1.5, extrapolated
306.0 mm); the reference is a3 at dt/4 (``REFERENCE_RUN``).  Neither the SPH case (no air) nor lubrication theory has this air.

This one module does everything: it writes an interFoam case from parameters (every dictionary
is generated here), runs it serially (blockMesh, setFields, interFoam; restarting from the last
written time if the case exists), extracts the front L(t) and the film profile h(x) from the
written alpha fields, and stores them under ``reference_data/`` as data files (``# key: value``
header lines, then a CSV table).  The loader (:func:`load_front`, :func:`load_profiles`,
:func:`load_convergence`, :func:`richardson`) reads the stored data only: no OpenFOAM is needed
to use the reference.

Set-up (plate frame, as the SPH case): x down the plate from the back wall, y normal to it,
gravity (g sin theta, -g cos theta) with g = 9.8 m/s2.  Walls: the plate y = 0, the back wall
x = 0 and the far end x = ``LENGTH`` (never reached: checked), all no-slip, p_rgh
fixedFluxPressure, alpha.water zeroGradient (interFoam's neutral wall: a 90-degree contact
angle, no contact-angle model).  The top y = ``HEIGHT`` is open to the atmosphere: p_rgh
totalPressure with p0 = 0 (outflow at p_rgh = 0, inflow at p_rgh = -|U|^2/2 rho), U
pressureInletOutletVelocity, alpha.water inletOutlet (air flows in).  One cell thick, empty
front and back.  The oil is the case's material (rho 965 kg/m3, nu 98e-6 m2/s, sigma 20.9e-3
N/m); the air above is rho 1.2 kg/m3, nu 1.5e-5 m2/s (not in the SPH case, which has no air).

Front.  h(x) = integral of alpha.water over the column (sum of alpha dy); the front x_f is the
end of the oil of the last column where h exceeds ``FRONT_THRESHOLD`` = 1 % of the block
height (0.1 mm): its left face plus dx min(1, h_i / h_(i-1)), the column's oil laid at the
thickness of the column behind it (:func:`_front`); L = x_f - 0.05 m (the tank exit).  SPH's front
(sphbench.metrics.front.front_along_floor) is the last bulk particle near the plate plus half a
spacing, i.e. where a film one particle thick (d = 0.125-1 mm) ends: the two agree where the
nose is steep, which it is (the front files also carry L at 5 % of H, 0.5 mm, to show how much
the threshold matters).

Usage (from the repository root, with the venv's python):
    python reference_data/interfoam_slope.py run m1        # writes and runs /tmp/foam_slope/m1
    python reference_data/interfoam_slope.py extract m1    # writes reference_data/interfoam_slope_m1_*.csv
    python reference_data/interfoam_slope.py convergence   # writes interfoam_slope_convergence.csv
"""
from __future__ import annotations

import datetime as _dt
import math
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from sphbench.reference_data import header_csv

HERE = Path(__file__).resolve().parent
RUN_ROOT = Path(os.environ.get("FOAM_SLOPE_ROOT", "/tmp/foam_slope"))
WM_PROJECT_DIR = "/usr/share/openfoam"

# the case (benchmarks/cases/slope.toml, benchmarks/materials.toml: silicone_oil_kf96_100cs)
THETA_DEG = 19.5
G = 9.8
BLOCK_H = 0.010            # m
BLOCK_B = 0.050            # m (= the tank exit)
RHO_OIL, NU_OIL, SIGMA = 965.0, 98.0e-6, 20.9e-3
RHO_AIR, NU_AIR = 1.2, 1.5e-5  # air at about 20 C (not in the SPH case)

# the domain
LENGTH = 9 * BLOCK_B       # 0.45 m along the plate (the front is at about 0.42 m at 2.5 s)
HEIGHT = 0.022             # m normal to the plate
DEPTH = 1.0e-3             # m, one cell (2D)
Y_FILM, Y_BLOCK = 0.004, BLOCK_H   # y-block boundaries: uniform film layer, graded layer to the block top
GRADE_MID, GRADE_TOP = 2.0, 3.0    # last/first cell size in the layers [Y_FILM, Y_BLOCK] and [Y_BLOCK, HEIGHT]

END_TIME, WRITE_INTERVAL = 2.5, 0.05
PROFILE_TIMES = (0.5, 1.0, 1.5, 2.0, 2.5)
MAX_CO, MAX_ALPHA_CO = 0.5, 0.5
FRONT_THRESHOLD = 0.01 * BLOCK_H       # 0.1 mm
FRONT_THRESHOLD_ALT = 0.05 * BLOCK_H   # 0.5 mm

#: meshes: cells along the 50 mm block (x), in the film layer, the middle layer and the top layer (y).
#: m1-m3 refine by exactly 1.5 in x and in the uniform film layer (and approximately in the
#: graded layers, whose end-to-end grading is kept); m0 is the set-up check.
MESHES = {
    "m0": (22, 4, 4, 2),
    "m1": (44, 8, 8, 4),
    "m2": (66, 12, 12, 6),
    "m3": (99, 18, 18, 9),
    # diagnostics of the convergence: m1 refined along the plate only (m3's dx) and across it only (m3's y)
    "m1x": (99, 8, 8, 4),
    "m1y": (44, 18, 18, 9),
    # a second family with near-square cells on the plate (dx / dy = 1.14 instead of 2.27), refined by 1.5:
    # m1x showed the elongated cells trap more air under the advancing front
    "a1": (44, 4, 4, 4),
    "a2": (66, 6, 6, 6),
    "a3": (99, 9, 9, 9),
}
REFINEMENT_RATIO = 1.5
#: two families of three meshes refined by REFINEMENT_RATIO: "m" (cells on the plate 2.27 times longer
#: than high) and "a" (1.14); REFERENCE_FAMILY is the one the loader returns by default
FAMILIES = {"m": ("m1", "m2", "m3"), "a": ("a1", "a2", "a3")}
REFERENCE_FAMILY = "a"
CONVERGENCE_MESHES = FAMILIES[REFERENCE_FAMILY]
#: the finest mesh of the reference family
REFERENCE_MESH = CONVERGENCE_MESHES[-1]
#: its time-step study (maxCo, maxAlphaCo and maxDeltaT x 1, 1/2, 1/4), refined by 2
TIME_STEP_RUNS = (REFERENCE_MESH, f"{REFERENCE_MESH}_halfdt", f"{REFERENCE_MESH}_quarterdt")
#: the run SPH is compared with: the reference mesh at the smallest time step
REFERENCE_RUN = TIME_STEP_RUNS[-1]
#: the seed's other angles with a reference: the reference mesh's time-step study on a plate at that
#: angle (the same runs with the suffix _theta<deg>; their files' provenance says the angle)
OTHER_ANGLES = (26.3,)


def angle_runs(theta_deg: float) -> tuple[str, ...]:
    """The time-step study (dt, dt/2, dt/4 on the reference mesh) at ``theta_deg``."""
    if abs(theta_deg - THETA_DEG) < 1e-9:
        return TIME_STEP_RUNS
    return tuple(f"{r}_theta{theta_deg:g}" for r in TIME_STEP_RUNS)


#: the run SPH is compared with at each angle that has one
REFERENCE_RUNS = {THETA_DEG: REFERENCE_RUN, **{th: angle_runs(th)[-1] for th in OTHER_ANGLES}}


def reference_run(theta_deg: float) -> str | None:
    """The reference run at ``theta_deg`` (within 1e-9 degrees), or None where there is none."""
    return next((r for th, r in REFERENCE_RUNS.items() if abs(th - theta_deg) < 1e-9), None)


DIAGNOSTIC_RUNS = ("m1_halfdt", "m1_m3dt", "m2_halfdt", "m1x", "m1y", "m1_ca45", "a1_halfdt", "a2_halfdt", "a3_halfdt", "a3_quarterdt")

SCHEMES = {
    "ddt": "Euler",
    "grad": "Gauss linear",
    "div(rhoPhi,U)": "Gauss linearUpwind grad(U)",
    "div(phi,alpha)": "Gauss vanLeer",
    "div(phirb,alpha)": "Gauss linear",
    "div(((rho*nuEff)*dev2(T(grad(U)))))": "Gauss linear",
    "laplacian": "Gauss linear corrected",
    "interpolation": "linear",
    "snGrad": "corrected",
}
TOLERANCES = {
    "p_rgh": "GAMG (GaussSeidel), abs 1e-7, rel 0.05; final corrector rel 0",
    "U": "smoothSolver (symGaussSeidel), abs 1e-7, rel 0 (momentum predictor on)",
    "alpha": "MULES, MULESCorr yes, nAlphaCorr 2, nAlphaSubCycles 1, cAlpha 1, nLimiterIter 3, abs 1e-8",
    "PIMPLE": "nOuterCorrectors 1, nCorrectors 3, nNonOrthogonalCorrectors 0",
}


# ----------------------------------------------------------------------------- the case

def mesh_spec(name: str) -> dict:
    """The mesh of run ``name``: a key of MESHES, or one with the suffix ``_halfdt`` (the same
    mesh with maxCo, maxAlphaCo and maxDeltaT halved: the time-step check; ``_quarterdt``
    quartered, for its order) or ``_ca45`` (a
    45-degree static contact angle on the walls instead of the neutral wall: a diagnostic of
    the air the advancing front traps under the oil, not the case's physics); a last suffix
    ``_theta<deg>`` runs it on a plate at that angle instead of THETA_DEG."""
    stem, tagged, angle = name.partition("_theta")
    theta = float(angle) if tagged else THETA_DEG
    base, _, variant = stem.partition("_")
    if variant not in ("", "halfdt", "quarterdt", "ca45", "m3dt"):
        raise ValueError(f"unknown run {name!r}")
    nb, n1, n2, n3 = MESHES[base]
    nx = int(round(nb * LENGTH / BLOCK_B))
    dx, dy = LENGTH / nx, Y_FILM / n1
    factor = {"halfdt": 0.5, "quarterdt": 0.25, "m3dt": _m3_dt() / capillary_dt(min(dx, dy))}.get(variant, 1.0)
    return {"name": name, "mesh": base, "nx": nx, "ny": (n1, n2, n3), "cells": nx * (n1 + n2 + n3),
            "dx": dx, "dy_film": dy, "dt_factor": factor,
            "contact_angle_deg": 45.0 if variant == "ca45" else None, "theta_deg": theta}


def _m3_dt() -> float:
    nb, n1, _, _ = MESHES["m3"]
    return capillary_dt(min(BLOCK_B / nb, Y_FILM / n1))


def capillary_dt(dx_min: float) -> float:
    """Brackbill, Kothe & Zemach (1992)'s explicit surface-tension limit
    dt < sqrt((rho1 + rho2) dx^3 / (4 pi sigma)), with the smallest cell size."""
    return math.sqrt((RHO_OIL + RHO_AIR) * dx_min ** 3 / (4.0 * math.pi * SIGMA))


def _header(cls: str, obj: str, location: str = "") -> str:
    loc = f'    location    "{location}";\n' if location else ""
    return ("FoamFile\n{\n    version     2.0;\n    format      ascii;\n"
            f"    class       {cls};\n{loc}    object      {obj};\n}}\n\n")


NEUTRAL_WALL = "        type zeroGradient;\n"


def boundary_fields(walls: tuple[str, ...], alpha_wall: str | None = None) -> dict[str, str]:
    """The initial fields 0/U, 0/p_rgh and 0/alpha.water (zero) of a 2D two-phase case whose
    ``walls`` are no-slip with fixedFluxPressure, whose patch ``atmosphere`` is open (p_rgh
    totalPressure p0 = 0, U pressureInletOutletVelocity, alpha inletOutlet) and whose
    ``frontAndBack`` is empty; ``alpha_wall``: the walls' alpha condition (default the neutral
    wall, zeroGradient)."""
    def field(cls, obj, dims, internal, wall, atmos):
        s = _header(cls, obj, "0") + f"dimensions      {dims};\n\ninternalField   {internal};\n\nboundaryField\n{{\n"
        for w in walls:
            s += f"    {w}\n    {{\n{wall}    }}\n"
        s += f"    atmosphere\n    {{\n{atmos}    }}\n    frontAndBack\n    {{\n        type empty;\n    }}\n}}\n"
        return s

    return {
        "0/U": field("volVectorField", "U", "[0 1 -1 0 0 0 0]", "uniform (0 0 0)",
                     "        type noSlip;\n",
                     "        type pressureInletOutletVelocity;\n        value uniform (0 0 0);\n"),
        "0/p_rgh": field("volScalarField", "p_rgh", "[1 -1 -2 0 0 0 0]", "uniform 0",
                         "        type fixedFluxPressure;\n        value uniform 0;\n",
                         "        type totalPressure;\n        p0 uniform 0;\n        value uniform 0;\n"),
        "0/alpha.water": field("volScalarField", "alpha.water", "[0 0 0 0 0 0 0]", "uniform 0",
                               alpha_wall or NEUTRAL_WALL,
                               "        type inletOutlet;\n        inletValue uniform 0;\n        value uniform 0;\n"),
    }


def _dictionaries(spec: dict) -> dict[str, str]:
    th = math.radians(spec["theta_deg"])
    n1, n2, n3 = spec["ny"]
    nx = spec["nx"]
    ys = (0.0, Y_FILM, Y_BLOCK, HEIGHT)
    verts = []
    for y in ys:
        verts += [(0.0, y, 0.0), (LENGTH, y, 0.0)]
    for y in ys:
        verts += [(0.0, y, DEPTH), (LENGTH, y, DEPTH)]
    k = len(ys) * 2  # offset of the back-plane vertices

    def hexa(j):  # the block between y-levels j and j+1
        a, b, c, d = 2 * j, 2 * j + 1, 2 * j + 3, 2 * j + 2
        return (a, b, c, d, a + k, b + k, c + k, d + k)

    blocks = []
    for j, (n, grade) in enumerate(zip((n1, n2, n3), (1.0, GRADE_MID, GRADE_TOP))):
        blocks.append(f"    hex ({' '.join(map(str, hexa(j)))}) ({nx} {n} 1) simpleGrading (1 {grade:g} 1)")

    def face(a, b):  # a boundary quad from the front-plane edge a-b
        return f"({a} {b} {b + k} {a + k})"

    top = 2 * (len(ys) - 1)
    bm = _header("dictionary", "blockMeshDict", "system") + "convertToMeters 1;\n\nvertices\n(\n"
    bm += "".join(f"    ({x:.9g} {y:.9g} {z:.9g})\n" for x, y, z in verts) + ");\n\nblocks\n(\n"
    bm += "\n".join(blocks) + "\n);\n\nedges\n(\n);\n\nboundary\n(\n"
    bm += f"    plate\n    {{\n        type wall;\n        faces ( {face(0, 1)} );\n    }}\n"
    bm += "    backWall\n    {\n        type wall;\n        faces ( " + " ".join(face(2 * j + 2, 2 * j) for j in range(3)) + " );\n    }\n"
    bm += "    farWall\n    {\n        type wall;\n        faces ( " + " ".join(face(2 * j + 1, 2 * j + 3) for j in range(3)) + " );\n    }\n"
    bm += f"    atmosphere\n    {{\n        type patch;\n        faces ( {face(top + 1, top)} );\n    }}\n"
    bm += "    frontAndBack\n    {\n        type empty;\n        faces (\n"
    for j in range(3):
        a, b, c, d, e, f, g_, h = hexa(j)
        bm += f"            ({a} {d} {c} {b})\n            ({e} {f} {g_} {h})\n"
    bm += "        );\n    }\n);\n\nmergePatchPairs\n(\n);\n"

    d = {"system/blockMeshDict": bm}
    alpha_wall = None if spec["contact_angle_deg"] is None else (
        "        type constantAlphaContactAngle;\n"
        f"        theta0 {spec['contact_angle_deg']:g};\n        limit gradient;\n        value uniform 0;\n")
    d.update(boundary_fields(("plate", "backWall", "farWall"), alpha_wall))
    d["constant/g"] = (_header("uniformDimensionedVectorField", "g", "constant")
                       + "dimensions      [0 1 -2 0 0 0 0];\n"
                       + f"value           ({G * math.sin(th):.9g} {-G * math.cos(th):.9g} 0);\n")
    d["constant/transportProperties"] = (
        _header("dictionary", "transportProperties", "constant") + "phases (water air);\n\n"
        + f"water\n{{\n    transportModel  Newtonian;\n    nu              {NU_OIL:g};\n    rho             {RHO_OIL:g};\n}}\n\n"
        + f"air\n{{\n    transportModel  Newtonian;\n    nu              {NU_AIR:g};\n    rho             {RHO_AIR:g};\n}}\n\n"
        + f"sigma           {SIGMA:g};\n")
    d["constant/turbulenceProperties"] = _header("dictionary", "turbulenceProperties", "constant") + "simulationType  laminar;\n"
    dt_max = capillary_dt(min(spec["dx"], spec["dy_film"]))
    d["system/controlDict"] = (
        _header("dictionary", "controlDict", "system")
        + "application     interFoam;\nstartFrom       latestTime;\nstartTime       0;\n"
        + f"stopAt          endTime;\nendTime         {END_TIME:g};\ndeltaT          1e-05;\n"
        + f"writeControl    adjustableRunTime;\nwriteInterval   {WRITE_INTERVAL:g};\npurgeWrite      0;\n"
        + "writeFormat     ascii;\nwritePrecision  10;\nwriteCompression off;\ntimeFormat      general;\n"
        + "timePrecision   8;\nrunTimeModifiable no;\nadjustTimeStep  yes;\n"
        + f"maxCo           {MAX_CO * spec['dt_factor']:g};\nmaxAlphaCo      {MAX_ALPHA_CO * spec['dt_factor']:g};\n"
        + f"maxDeltaT       {dt_max * spec['dt_factor']:.6g};\n")
    sch = _header("dictionary", "fvSchemes", "system")
    sch += f"ddtSchemes\n{{\n    default {SCHEMES['ddt']};\n}}\n\ngradSchemes\n{{\n    default {SCHEMES['grad']};\n}}\n\n"
    sch += "divSchemes\n{\n    default none;\n"
    for key in ("div(rhoPhi,U)", "div(phi,alpha)", "div(phirb,alpha)", "div(((rho*nuEff)*dev2(T(grad(U)))))"):
        sch += f"    {key} {SCHEMES[key]};\n"
    sch += f"}}\n\nlaplacianSchemes\n{{\n    default {SCHEMES['laplacian']};\n}}\n\n"
    sch += f"interpolationSchemes\n{{\n    default {SCHEMES['interpolation']};\n}}\n\n"
    sch += f"snGradSchemes\n{{\n    default {SCHEMES['snGrad']};\n}}\n"
    d["system/fvSchemes"] = sch
    d["system/fvSolution"] = (
        _header("dictionary", "fvSolution", "system") + "solvers\n{\n"
        + '    "alpha.water.*"\n    {\n        nAlphaCorr 2;\n        nAlphaSubCycles 1;\n        cAlpha 1;\n'
        + "        MULESCorr yes;\n        nLimiterIter 3;\n        solver smoothSolver;\n        smoother symGaussSeidel;\n"
        + "        tolerance 1e-8;\n        relTol 0;\n    }\n"
        + '    "pcorr.*"\n    {\n        solver PCG;\n        preconditioner DIC;\n        tolerance 1e-6;\n        relTol 0;\n    }\n'
        + "    p_rgh\n    {\n        solver GAMG;\n        smoother GaussSeidel;\n        tolerance 1e-7;\n        relTol 0.05;\n    }\n"
        + "    p_rghFinal\n    {\n        $p_rgh;\n        relTol 0;\n    }\n"
        + '    "U.*"\n    {\n        solver smoothSolver;\n        smoother symGaussSeidel;\n        tolerance 1e-7;\n        relTol 0;\n    }\n'
        + "}\n\nPIMPLE\n{\n    momentumPredictor yes;\n    nOuterCorrectors 1;\n    nCorrectors 3;\n"
        + "    nNonOrthogonalCorrectors 0;\n}\n\nrelaxationFactors\n{\n    equations\n    {\n        \".*\" 1;\n    }\n}\n")
    d["system/setFieldsDict"] = (
        _header("dictionary", "setFieldsDict", "system")
        + "defaultFieldValues\n(\n    volScalarFieldValue alpha.water 0\n);\n\nregions\n(\n    boxToCell\n    {\n"
        + f"        box (-1 -1 -1) ({BLOCK_B:g} {BLOCK_H:g} 1);\n"
        + "        fieldValues\n        (\n            volScalarFieldValue alpha.water 1\n        );\n    }\n);\n")
    return d


def _env() -> dict:
    env = dict(os.environ)
    env.setdefault("WM_PROJECT_DIR", WM_PROJECT_DIR)
    env["OMP_NUM_THREADS"] = "1"
    return env


def _run(cmd: list[str], case: Path, log: str) -> None:
    with open(case / log, "a") as out:
        r = subprocess.run(cmd + ["-case", str(case)], stdout=out, stderr=subprocess.STDOUT, env=_env())
    if r.returncode:
        raise RuntimeError(f"{' '.join(cmd)} failed ({r.returncode}); see {case / log}")


def write_dictionaries(case: Path, dictionaries: dict[str, str]) -> Path:
    """Write ``dictionaries`` (relative path -> text) into ``case`` and make its mesh, initial
    fields, cell centres and volumes (blockMesh, setFields, postProcess); an existing case is
    left as it is (a restart)."""
    if (case / "constant" / "polyMesh" / "owner").exists():
        return case
    for rel, text in dictionaries.items():
        p = case / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
    _run(["blockMesh"], case, "log.blockMesh")
    _run(["setFields"], case, "log.setFields")
    _run(["postProcess", "-func", "writeCellCentres", "-time", "0"], case, "log.postProcess")
    _run(["postProcess", "-func", "writeCellVolumes", "-time", "0"], case, "log.postProcess")
    return case


def run_interfoam(case: Path) -> Path:
    """Run interFoam serially on one core in ``case`` (it restarts from the last written time);
    each invocation's wall time is appended to ``wall_times.txt``."""
    t0 = time.time()
    _run(["interFoam"], case, "log.interFoam")
    with open(case / "wall_times.txt", "a") as f:
        f.write(f"{time.time() - t0:.1f}\n")
    return case


def write_case(name: str, root: Path = RUN_ROOT) -> Path:
    """Write the case directory ``root/name`` (see :func:`write_dictionaries`)."""
    case = root / name
    if (case / "constant" / "polyMesh" / "owner").exists():
        return case
    return write_dictionaries(case, _dictionaries(mesh_spec(name)))


def run_case(name: str, root: Path = RUN_ROOT) -> Path:
    """Write (if needed) and run the case serially on one core (:func:`run_interfoam`)."""
    return run_interfoam(write_case(name, root))


# ----------------------------------------------------------------------------- extraction

def _internal_field(path: Path, n: int) -> np.ndarray:
    text = path.read_text()
    m = re.search(r"internalField\s+(uniform|nonuniform)", text)
    if m.group(1) == "uniform":
        v = re.search(r"internalField\s+uniform\s+([^;]+);", text).group(1).strip()
        if v.startswith("("):
            return np.tile(np.array(v.strip("()").split(), dtype=float), (n, 1))
        return np.full(n, float(v))
    body = text[m.end():]
    count = int(re.search(r"\d+", body).group(0))
    start = body.index("(")
    if "vector" in body[:start]:
        vals = re.findall(r"\(([^()]*)\)", body[start + 1:], flags=0)[:count]
        return np.array([v.split() for v in vals], dtype=float)
    arr = np.array(body[start + 1:].split(")", 1)[0].split(), dtype=float)
    assert len(arr) == count
    return arr


def _times(case: Path) -> list[str]:
    out = []
    for p in case.iterdir():
        try:
            float(p.name)
        except ValueError:
            continue
        if (p / "alpha.water").exists():
            out.append(p.name)
    return sorted(out, key=float)


def _front(x, h, threshold):
    """The front of the columns' oil: i the last column with h above ``threshold``, its oil
    laid at the thickness of the column behind it: x_f = (left face of i) + dx min(1, h_i / h_(i-1)).
    A block ending on a face gives that face; a partly filled last column a part of it."""
    above = np.flatnonzero(h > threshold)
    if len(above) == 0:
        return float("nan")
    i = int(above[-1])
    dx = float(x[1] - x[0])
    fill = 1.0 if i == 0 or h[i - 1] <= 0.0 else min(1.0, float(h[i] / h[i - 1]))
    return float(x[i] - 0.5 * dx + fill * dx)


def columns(case: Path, spec: dict):
    """(x of the column centres, column index of each cell, cell volume / depth)."""
    c = _internal_field(case / "0" / "C", spec["cells"])
    v = _internal_field(case / "0" / "V", spec["cells"])
    ix = np.floor(c[:, 0] / spec["dx"]).astype(int)
    x = (np.arange(spec["nx"]) + 0.5) * spec["dx"]
    return x, ix, v / DEPTH, c[:, 1]


def _log_stats(case: Path) -> dict:
    text = (case / "log.interFoam").read_text()
    dts = np.array([float(v) for v in re.findall(r"^deltaT = (\S+)", text, flags=re.M)])
    co = np.array([float(v) for v in re.findall(r"^Courant Number mean: \S+ max: (\S+)", text, flags=re.M)])
    aco = np.array([float(v) for v in re.findall(r"^Interface Courant Number mean: \S+ max: (\S+)", text, flags=re.M)])
    steps = len(re.findall(r"^Time = ", text, flags=re.M))
    version = re.search(r"OPENFOAM=(\d+)", text)
    build = re.search(r"Build\s*:\s*(.+)", text)
    walls = [float(s) for s in (case / "wall_times.txt").read_text().split()] if (case / "wall_times.txt").exists() else []
    return {"dt": dts, "co": co, "aco": aco, "steps": steps, "version": "v" + version.group(1) if version else "?",
            "build": build.group(1).strip() if build else "?", "wall": sum(walls), "restarts": max(len(walls) - 1, 0)}


def extract(name: str, root: Path = RUN_ROOT, out_dir: Path = HERE) -> None:
    """Write ``interfoam_slope_<name>_front.csv`` and ``interfoam_slope_<name>_profiles.csv``."""
    case = root / name
    spec = mesh_spec(name)
    x, ix, area, yc = columns(case, spec)
    wall_row = yc < spec["dy_film"]          # the cells on the plate
    rows, profiles = [], {}
    for tname in _times(case):
        t = float(tname)
        a = _internal_field(case / tname / "alpha.water", spec["cells"])
        h = np.bincount(ix, weights=a * area, minlength=spec["nx"]) / spec["dx"]
        xf = _front(x, h, FRONT_THRESHOLD)
        xf5 = _front(x, h, FRONT_THRESHOLD_ALT)
        # the connected current: the run of columns with h above the threshold that holds the
        # thickest column; oil beyond its end (drops, wisps, diffused alpha) is ahead_area
        above = h > FRONT_THRESHOLD
        j = int(np.argmax(h))
        while j + 1 < len(x) and above[j + 1]:
            j += 1
        xc = _front(x[: j + 1], h[: j + 1], FRONT_THRESHOLD)
        # air in the plate's cell row under the film (h > 1 mm): the advancing front traps some
        a_wall = np.zeros(spec["nx"])
        a_wall[ix[wall_row]] = a[wall_row]
        under = h > 1e-3
        wall_air = float(np.mean(1.0 - a_wall[under]) * spec["dy_film"]) if under.any() else 0.0
        rows.append({"t": t, "x_front": xf, "L": xf - BLOCK_B, "L_5pct": xf5 - BLOCK_B, "L_connected": xc - BLOCK_B,
                     "wall_air": wall_air, "wall_alpha_min": float(a_wall[under].min()) if under.any() else 1.0,
                     "oil_area": float(np.sum(a * area)), "ahead_area": float(np.sum(h[j + 1:]) * spec["dx"]),
                     "alpha_min": float(a.min()), "alpha_max": float(a.max()),
                     "h_far_end": float(h[-1]), "oil_above_y": float(np.max(yc[a > 1e-3])) if np.any(a > 1e-3) else 0.0})
        for tp in PROFILE_TIMES:
            if abs(t - tp) < 1e-6:
                profiles[tp] = h
    front = pd.DataFrame(rows)
    st = _log_stats(case)
    dtcap = capillary_dt(min(spec["dx"], spec["dy_film"]))
    f = spec["dt_factor"]
    y_edges = _y_edges(spec)
    head = {
        "title": f"interFoam reference of the seed's slope flow at {spec['theta_deg']:g} degrees, mesh {name}: the front L(t)",
        "code": f"OpenFOAM {st['version']} (Debian package openfoam {_dpkg_version()}), solver interFoam (VOF, MULES), serial, one core",
        "build": st["build"],
        "case": "benchmarks/cases/slope.toml: 10 mm x 50 mm block of silicone_oil_kf96_100cs at rest against the back wall at t = 0",
        "oil": f"rho {RHO_OIL:g} kg/m3, nu {NU_OIL:g} m2/s, sigma {SIGMA:g} N/m",
        "air": f"rho {RHO_AIR:g} kg/m3, nu {NU_AIR:g} m2/s (air above the oil; not in the SPH case)",
        "gravity": f"g = {G:g} m/s2 at theta = {spec['theta_deg']:g} deg: ({G * math.sin(math.radians(spec['theta_deg'])):.6g}, {-G * math.cos(math.radians(spec['theta_deg'])):.6g}) m/s2",
        "domain": f"x 0..{LENGTH:g} m, y 0..{HEIGHT:g} m, one cell thick ({DEPTH:g} m, empty front and back)",
        "mesh": (f"{name}: {spec['nx']} x {sum(spec['ny'])} = {spec['cells']} cells; dx = {spec['dx'] * 1e3:.4g} mm uniform; "
                 f"y: {spec['ny'][0]} uniform cells of {spec['dy_film'] * 1e3:.4g} mm in 0..{Y_FILM * 1e3:g} mm, "
                 f"{spec['ny'][1]} graded x{GRADE_MID:g} in {Y_FILM * 1e3:g}..{Y_BLOCK * 1e3:g} mm, "
                 f"{spec['ny'][2]} graded x{GRADE_TOP:g} in {Y_BLOCK * 1e3:g}..{HEIGHT * 1e3:g} mm "
                 f"(largest cell {np.max(np.diff(y_edges)) * 1e3:.3g} mm); blockMesh"),
        "boundaries": ("plate y = 0, back wall x = 0, far wall x = L: noSlip, p_rgh fixedFluxPressure; "
                       "top y = H: open atmosphere, p_rgh totalPressure p0 0, U pressureInletOutletVelocity, alpha inletOutlet (inlet 0)"),
        "contact_angle": ("alpha.water zeroGradient on every wall: interFoam's neutral wall, a 90-degree contact angle (no contact-angle model, no hysteresis)"
                          if spec["contact_angle_deg"] is None else
                          f"DIAGNOSTIC, not the case: constantAlphaContactAngle theta0 {spec['contact_angle_deg']:g} deg (limit gradient) on every wall"),
        "schemes": "; ".join(f"{k} {v}" for k, v in SCHEMES.items()),
        "tolerances": "; ".join(f"{k}: {v}" for k, v in TOLERANCES.items()),
        "time_step": (f"adjustable, maxCo {MAX_CO * f:.4g}, maxAlphaCo {MAX_ALPHA_CO * f:.4g}, maxDeltaT {dtcap * f:.4g} s = "
                      f"{'%.4g x ' % f if f < 1 else ''}the capillary limit "
                      f"sqrt((rho1+rho2) dx^3/(4 pi sigma)) at the smallest cell ({min(spec['dx'], spec['dy_film']) * 1e3:.4g} mm); "
                      f"dt used {st['dt'].min():.3g}..{st['dt'].max():.3g} s (mean {st['dt'].mean():.3g}); "
                      f"max Courant {st['co'].max():.3g}, max interface Courant {st['aco'].max():.3g}"),
        "dt_capillary_s": f"{dtcap:.6g}",
        "dt_max_s": f"{st['dt'].max():.6g}",
        "max_courant": f"{st['co'].max():.4g}",
        "max_interface_courant": f"{st['aco'].max():.4g}",
        "steps": str(st["steps"]),
        "wall_time_s": f"{st['wall']:.0f}",
        "restarts": str(st["restarts"]),
        "date": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "command": f"python reference_data/interfoam_slope.py run {name} && python reference_data/interfoam_slope.py extract {name}",
        "front_definition": (f"h(x) = sum of alpha.water dy over the column; x_front = largest x with h > {FRONT_THRESHOLD * 1e3:g} mm "
                             f"(1 % of H): i the last such column, x_front = its left face + dx min(1, h_i/h_(i-1)) (its oil laid at the thickness behind it; a sharp edge on a face gives the face); L = x_front - {BLOCK_B:g} m; L_5pct at h = {FRONT_THRESHOLD_ALT * 1e3:g} mm; "
                             "L_connected: the end of the run of columns above the threshold that holds the thickest column (differs from L if oil lies ahead)"),
        "columns": ("t [s], x_front [m], L [m], L_5pct [m], L_connected [m], oil_area [m2] (sum alpha dV / depth; block 5e-4), "
                    "wall_air [m] (mean over the columns with h > 1 mm of (1 - alpha) in the plate's cell row, times its height: "
                    "the air the advancing front traps under the oil, as a layer thickness), wall_alpha_min (the least alpha there), "
                    "ahead_area [m2] (oil beyond the connected front), alpha_min, alpha_max, h_far_end [m] (h in the last column), "
                    "oil_above_y [m] (highest cell centre with alpha > 1e-3)"),
    }
    _write(out_dir / f"interfoam_slope_{name}_front.csv", head, front)
    if profiles:
        prof = pd.DataFrame({"x": x, **{f"h_{tp:g}": profiles[tp] for tp in sorted(profiles)}})
        head2 = dict(head)
        head2["title"] = f"interFoam reference of the seed's slope flow at {spec['theta_deg']:g} degrees, mesh {name}: the film profile h(x)"
        head2["columns"] = "x [m] (column centre), h_<t> [m]: sum of alpha.water dy over the column at t s"
        _write(out_dir / f"interfoam_slope_{name}_profiles.csv", head2, prof)


def _y_edges(spec):
    edges = [0.0]
    for (y0, y1), n, grade in zip(((0.0, Y_FILM), (Y_FILM, Y_BLOCK), (Y_BLOCK, HEIGHT)), spec["ny"], (1.0, GRADE_MID, GRADE_TOP)):
        r = grade ** (1.0 / (n - 1)) if n > 1 else 1.0
        w = r ** np.arange(n)
        edges += list(y0 + (y1 - y0) * np.cumsum(w) / w.sum())
    return np.array(edges)


def _dpkg_version() -> str:
    try:
        out = subprocess.run(["dpkg-query", "-W", "-f=${Version}", "openfoam"], capture_output=True, text=True)
        return out.stdout.strip() or "?"
    except OSError:
        return "?"


def _write(path: Path, head: dict, table: pd.DataFrame) -> None:
    lines = [f"# {k}: {v}" for k, v in head.items()]
    path.write_text("\n".join(lines) + "\n" + table.to_csv(index=False, float_format="%.9g"))


# ----------------------------------------------------------------------------- convergence

def richardson(f1: float, f2: float, f3: float, r: float = REFINEMENT_RATIO) -> dict:
    """Observed order and Richardson extrapolation from three solutions, coarse f1 to fine f3,
    with a constant refinement ratio r: p = ln((f1 - f2) / (f2 - f3)) / ln r,
    f_inf = f3 + (f3 - f2) / (r^p - 1); GCI of the fine solution with safety factor 1.25
    (Roache).  Only monotone convergence, (f1 - f2) / (f2 - f3) > 1 (p > 0), gives an
    extrapolation; otherwise ``extrapolated`` and ``gci_fine`` are NaN, ``order`` is the
    observed one (negative when the differences grow: no convergence seen) and ``converging``
    is False."""
    ratio = (f1 - f2) / (f2 - f3)
    p = math.log(ratio) / math.log(r) if ratio > 0 else float("nan")
    out = {"order": p, "ratio": ratio, "converging": bool(ratio > 1.0),
           "extrapolated": float("nan"), "gci_fine": float("nan")}
    if ratio > 1.0:
        out["extrapolated"] = f3 + (f3 - f2) / (r ** p - 1.0)
        out["gci_fine"] = 1.25 * abs((f3 - f2) / f3) / (r ** p - 1.0)
    return out


def write_convergence(out_dir: Path = HERE) -> None:
    rows = []
    names = [n for fam in FAMILIES.values() for n in fam]
    names += [n for n in DIAGNOSTIC_RUNS if (out_dir / f"interfoam_slope_{n}_front.csv").exists()]
    angle_family = {r: f"theta{th:g}" for th in OTHER_ANGLES for r in angle_runs(th)}
    names += [n for n in angle_family if (out_dir / f"interfoam_slope_{n}_front.csv").exists()]
    for name in names:
        attrs, front = _read(out_dir / f"interfoam_slope_{name}_front.csv")
        spec = mesh_spec(name)
        end = front.iloc[-1]
        family = next((k for k, v in FAMILIES.items() if name in v), angle_family.get(name, "diagnostic"))
        rows.append({"mesh": name, "family": family, "theta_deg": spec["theta_deg"],
                     "cells": spec["cells"], "dx_mm": spec["dx"] * 1e3, "dy_plate_mm": spec["dy_film"] * 1e3,
                     "dt_max_s": float(attrs["dt_max_s"]), "t_end": end["t"], "L_end": end["L"], "L_5pct_end": end["L_5pct"],
                     "wall_air_end_um": end["wall_air"] * 1e6, "steps": int(attrs["steps"]), "wall_time_s": float(attrs["wall_time_s"])})
    tab = pd.DataFrame(rows)
    head = {
        "title": (f"interFoam reference of the seed's slope flow at {THETA_DEG:g} degrees: mesh and time-step convergence of "
                  f"L({END_TIME:g} s); the time-step study also at {', '.join(f'{t:g}' for t in OTHER_ANGLES)} degrees"),
        "refinement_ratio": f"{REFINEMENT_RATIO:g}",
        "reference_family": REFERENCE_FAMILY,
    }
    for fam in FAMILIES:
        conv = tab[tab["family"] == fam]
        rc = richardson(*conv["L_end"])
        r5 = richardson(*conv["L_5pct_end"])
        head.update({
            f"{fam}_converging": str(rc["converging"]),
            f"{fam}_observed_order": f"{rc['order']:.6g}",
            f"{fam}_richardson_L_end_m": f"{rc['extrapolated']:.6g}",
            f"{fam}_gci_fine": f"{rc['gci_fine']:.6g}",
            f"{fam}_converging_5pct": str(r5["converging"]),
            f"{fam}_observed_order_5pct": f"{r5['order']:.6g}",
            f"{fam}_richardson_L_5pct_end_m": f"{r5['extrapolated']:.6g}",
        })
    # the time step on the reference mesh: dt, dt/2, dt/4 (maxCo, maxAlphaCo and maxDeltaT scaled together)
    for th in (THETA_DEG,) + OTHER_ANGLES:
        runs = angle_runs(th)
        dt_tab = tab.set_index("mesh").reindex(list(runs))
        if not dt_tab["L_end"].notna().all():
            continue
        rt = richardson(*dt_tab["L_end"], r=2.0)
        key = "time_step" if th == THETA_DEG else f"theta{th:g}_time_step"
        head.update({
            f"{key}_runs": " ".join(runs),
            f"{key}_converging": str(rt["converging"]),
            f"{key}_observed_order": f"{rt['order']:.6g}",
            f"{key}_richardson_L_end_m": f"{rt['extrapolated']:.6g}",
            f"{key}_gci_fine": f"{rt['gci_fine']:.6g}",
        })
    head.update({
        "families": ("m: m1-m3, dx/dy = 2.27 on the plate (1.136/0.5, 0.758/0.333, 0.505/0.222 mm); "
                     "a: a1-a3, dx/dy = 1.14 (1.136/1.0, 0.758/0.667, 0.505/0.444 mm); each refined by 1.5 in x and y"),
        "method": ("p = ln((L1 - L2)/(L2 - L3))/ln r, L_inf = L3 + (L3 - L2)/(r^p - 1), GCI = 1.25 |(L3 - L2)/L3|/(r^p - 1); "
                   "1 coarse, 3 fine; no extrapolation unless (L1 - L2)/(L2 - L3) > 1 (reference_data/interfoam_slope.py richardson)"),
        "date": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "command": "python reference_data/interfoam_slope.py convergence",
        "diagnostics": ("rows of family diagnostic are in no mesh estimate (time_step_* uses the reference mesh's "
                        "dt, dt/2 and dt/4 rows): <mesh>_halfdt = that mesh with maxCo, maxAlphaCo and "
                        "maxDeltaT halved (_quarterdt: quartered); m1_m3dt = m1 with them scaled to m3's maxDeltaT; m1x = m1 with m3's dx (along the "
                        "plate only); m1y = m1 with m3's cells across the plate (and so m3's capillary dt); m1_ca45 = m1 with a "
                        "45-degree static contact angle (not the case's neutral wall)"),
        "columns": ("mesh, family (m, a, diagnostic, or theta<deg>: the time-step study at another angle), theta_deg, cells, dx_mm, dy_plate_mm (the uniform cells next to the plate), "
                    "dt_max_s, t_end [s], L_end [m], L_5pct_end [m], wall_air_end_um (air in the plate's cell row under "
                    "the film at the end, as a layer), steps, wall_time_s"),
    })
    _write(out_dir / "interfoam_slope_convergence.csv", head, tab)


# ----------------------------------------------------------------------------- loader

def _read(path: Path) -> tuple[dict, pd.DataFrame]:
    return header_csv.read_file(path)


def load_front(mesh: str = REFERENCE_RUN) -> tuple[dict, pd.DataFrame]:
    """(provenance header, table t, x_front, L, L_5pct, L_connected, oil_area, ...) of one mesh."""
    return _read(HERE / f"interfoam_slope_{mesh}_front.csv")


def load_profiles(mesh: str = REFERENCE_RUN) -> tuple[dict, pd.DataFrame]:
    """(provenance header, table x, h_0.5, h_1, h_1.5, h_2, h_2.5) of one mesh [m]."""
    return _read(HERE / f"interfoam_slope_{mesh}_profiles.csv")


def load_convergence(family: str = REFERENCE_FAMILY) -> tuple[dict, pd.DataFrame, dict]:
    """(header, table of every run, Richardson dict {order, extrapolated, gci_fine, ratio, converging}
    of L(2.5 s) of the ``family``'s three meshes, recomputed from the table: see :func:`richardson`)."""
    attrs, tab = _read(HERE / "interfoam_slope_convergence.csv")
    conv = tab[tab["family"] == family]
    return attrs, tab, richardson(*conv["L_end"], r=float(attrs["refinement_ratio"]))


if __name__ == "__main__":
    cmd = sys.argv[1]
    if cmd == "run":
        run_case(sys.argv[2])
    elif cmd == "write":
        write_case(sys.argv[2])
    elif cmd == "extract":
        extract(sys.argv[2])
    elif cmd == "convergence":
        write_convergence()
    else:
        raise SystemExit(__doc__)
