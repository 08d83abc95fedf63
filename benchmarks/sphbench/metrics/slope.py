"""A viscous current released down an inclined plate (the seed's Figs. 5-7)
against Huppert (1982)'s similarity solution for a fixed area on a slope
(:mod:`sphbench.reference_data.huppert_slope`).

The scene is in the plate's frame (x down the plate from the tank's back wall,
y normal to it); theta is the case's ``gravity_angle_deg``, A the oil's area
(N d^2), nu and rho its material's, gamma its surface tension.

Front.  x_f(t) is the leading edge of the connected bulk along the plate
(:func:`sphbench.metrics.front.front_along_floor`: stray particles do not
count).  The seed's L(t) = x_f - x_exit (``[metrics] exit_x``, the tank exit);
Huppert's x_N is measured from the rear of the release, i.e. from the back
wall: x_N is compared with x_f itself.

Metrics
  front_L_final_m               L at the last frame [m]
  huppert_rel_dev_final         (x_f - x_N) / x_N at the last frame
  huppert_rms_rel_dev           RMS of (x_f - x_N) / x_N over the fit window
  front_growth_exponent         slope of log x_f against log t over ``fit_window``
                                (Huppert: 1/3)
  front_speed_ratio_late_to_early  mean front speed over the second half of the run over
                                that over [0.2 s, half]: < 1 when L(t) decelerates
  reynolds_final                Re = q_N / nu = A / (2 nu t) at the end (Huppert's nose flux)
  slope_ratio_final             (h_N / x_N) / tan(theta): the neglected along-slope
                                pressure gradient, relative
  bond_final                    rho g h_N^2 / gamma, h_N = 3 A / (2 x_N) Huppert's nose height
  thickness_over_capillary_length  h_N / sqrt(gamma / (rho g))
  thickness_over_spacing        h_N / d: how many particles resolve the film at the end
  wall_crossings                fluid particles that crossed the plate or a wall
  ns_rel_dev_final              (L - L_NS) / L_NS at the end against the Navier-Stokes (interFoam,
                                VOF) reference: its finest near-square mesh at its smallest time step
                                (``reference_data.interfoam_slope.REFERENCE_RUN``)
                                where one exists (the case's block, oil and gravity at 19.5 and 26.3
                                degrees; NaN elsewhere: the gate on it says ``where``)
  ns_rms_rel_dev                RMS of (L - L_NS) / L_NS over the fit window, the same runs
"""
from __future__ import annotations

import math

import numpy as np

from sphbench.reference_data import huppert_slope as huppert

from ..expressions import evaluate
from .common import fluid, wall_crossings
from .front import front_along_floor
from ..dataset import run_materials

PARAMETERS = {
    "exit_x": "x of the tank exit [m] (number or expression of [parameters]): L = front - exit_x",
    "fit_window": "[t0, t1] in s: the late-time window of the growth-exponent fit (default [1.0, 2.5])",
}

#: the metrics ``compute`` returns (the union over its variants; the runner refuses others)
NAMES = frozenset({
    "bond_final",
    "front_L_final_m",
    "front_growth_exponent",
    "front_speed_ratio_late_to_early",
    "huppert_rel_dev_final",
    "huppert_rms_rel_dev",
    "ns_rel_dev_final",
    "ns_rms_rel_dev",
    "reynolds_final",
    "slope_ratio_final",
    "thickness_over_capillary_length",
    "thickness_over_spacing",
    "wall_crossings",
})



def _value(v, run):
    return float(evaluate(v, run.parameters)) if isinstance(v, str) else float(v)


def setup(ds, run) -> dict:
    """The numbers a comparison needs, from the dataset and the resolved run."""
    mat = run_materials(ds)[0]
    d = float(ds.attrs["spacing_m"])
    f = fluid(ds)
    return {
        "d": d,
        "area": f.sizes["particle"] * d * d,
        "nu": float(mat.kinematic_viscosity),
        "rho": float(mat.density),
        "gamma": float(mat.surface_tension or float("nan")),
        "theta": math.radians(float(run.physics.get("gravity_angle_deg", 0.0))),
        "g": float(run.physics["gravity"]),
        "exit_x": _value(run.case.metrics.get("exit_x", 0.0), run),
    }


#: the interFoam run the SPH fronts are compared with: the finest mesh of the reference family at its smallest time step
#: (near-square cells on the plate, whose L(2.5 s) settles within 0.5 mm: reference_data/README.md)
NS_MESH = "a3_quarterdt"
#: how figures and metric descriptions name it
NS_LABEL = "mesh a3 at dt/4"


def ns_front(s: dict, block: dict) -> tuple[np.ndarray, np.ndarray] | None:
    """(t, L) of the Navier-Stokes reference for the flow of ``setup``'s numbers ``s`` and the
    case's fluid ``block``, or None where none was computed (another angle, block, oil or g).
    The reference at 19.5 degrees is NS_MESH; at the other angles that have one
    (``interfoam_slope.REFERENCE_RUNS``), the same mesh and time step on that plate."""
    from sphbench.reference_data import interfoam_slope as ns

    run = ns.reference_run(math.degrees(s["theta"]))
    same = (run is not None and abs(s["g"] - ns.G) < 1e-12
            and abs(s["nu"] - ns.NU_OIL) < 1e-12 and abs(s["rho"] - ns.RHO_OIL) < 1e-9
            and abs(float(block["size"][0]) - ns.BLOCK_B) < 1e-12 and abs(float(block["size"][1]) - ns.BLOCK_H) < 1e-12
            and abs(s["exit_x"] - ns.BLOCK_B) < 1e-12)
    if not same:
        return None
    _, table = ns.load_front(run)
    return table["t"].to_numpy(), table["L"].to_numpy()


def lubrication_front(s: dict, block: dict) -> tuple[np.ndarray, np.ndarray] | None:
    """(t, L) of the stored lubrication solution (finest grid, no surface tension) for the flow of
    ``setup``'s numbers ``s`` and the case's fluid ``block``, or None where none is stored (another
    angle, block, oil or g)."""
    from sphbench.reference_data import thin_film_slope as film

    f = film.STORED_FLOW
    same = (abs(s["g"] - f["g"]) < 1e-12 and abs(s["nu"] - f["nu"]) < 1e-12
            and abs(float(block["size"][0]) - f["length"]) < 1e-12 and abs(float(block["size"][1]) - f["height"]) < 1e-12
            and abs(s["exit_x"] - f["length"]) < 1e-12)
    if not same:
        return None
    try:
        t, _, finest, _ = film.load_fronts(math.degrees(s["theta"]))
    except KeyError:
        return None
    return t, finest


def front_series(ds) -> tuple[np.ndarray, np.ndarray]:
    """(t, x_f(t)) for every frame."""
    f = fluid(ds)
    d = float(ds.attrs["spacing_m"])
    x = f["x"].values
    y = f["y"].values
    return ds["time"].values, np.array([front_along_floor(x[k], y[k], d) for k in range(x.shape[0])])


def compute(ds, run) -> dict[str, tuple[float, str, str]]:
    s = setup(ds, run)
    t, xf = front_series(ds)
    end = float(t[-1])
    t0, t1 = [float(v) for v in run.case.metrics.get("fit_window", [1.0, 2.5])]
    # frames fall on the nearest whole step, so the last may be up to dt / 2 before the end time
    if end < t1 - 0.5 * float(run.numerics["dt"]) - 1e-9:
        raise ValueError(f"the run ends at {end:g} s, before the end of the fit window [{t0:g}, {t1:g}] s")
    sel = (t >= t0 - 1e-12) & (t <= t1 + 1e-12)
    if sel.sum() < 3:
        raise ValueError(f"fit window [{t0:g}, {t1:g}] s holds fewer than 3 frames")
    xn = huppert.front_position(t[sel], s["area"], s["nu"], s["theta"], s["g"])
    dev = (xf[sel] - xn) / xn
    exponent = float(np.polyfit(np.log(t[sel]), np.log(xf[sel]), 1)[0])
    xn_end = float(huppert.front_position(end, s["area"], s["nu"], s["theta"], s["g"]))
    half = 0.5 * end
    early = (t >= 0.2 - 1e-12) & (t <= half + 1e-12)
    late = t >= half - 1e-12

    def mean_speed(m):
        tt, xx = t[m], xf[m]
        return (xx[-1] - xx[0]) / (tt[-1] - tt[0]) if len(tt) >= 2 else float("nan")

    ratio = mean_speed(late) / mean_speed(early)
    val = huppert.validity(end, s["area"], s["nu"], s["theta"], s["g"])
    h_n = float(huppert.front_height(end, s["area"], s["nu"], s["theta"], s["g"]))
    lc = math.sqrt(s["gamma"] / (s["rho"] * s["g"]))
    isothermal = "heat_conduction" not in run.physics.get("modules", [])     # the reference is isothermal
    ns = ns_front(s, run.geometry["fluid"][0]) if isothermal else None
    if ns is not None and end <= ns[0][-1] + 1e-9:
        L = xf - s["exit_x"]
        L_ns = np.interp(t, *ns)
        ns_final = float((L[-1] - L_ns[-1]) / L_ns[-1])
        ns_rms = float(np.sqrt(np.mean(((L[sel] - L_ns[sel]) / L_ns[sel]) ** 2)))
        ns_doc = f"interFoam {NS_LABEL}, L_NS = {L_ns[-1] * 1e3:.4g} mm at t = {end:g} s"
    else:
        ns_final = ns_rms = float("nan")
        ns_doc = "no Navier-Stokes reference for this flow (only 19.5 and 26.3 degrees, the case's block and oil)"
    return {
        "ns_rel_dev_final": (ns_final, "1", f"(L - L_NS) / L_NS at the end; {ns_doc}"),
        "ns_rms_rel_dev": (ns_rms, "1", f"RMS (L - L_NS) / L_NS over [{t0:g}, {t1:g}] s; {ns_doc}"),
        "front_L_final_m": (float(xf[-1] - s["exit_x"]), "m", f"L = front - tank exit (x = {s['exit_x']:g} m) at t = {end:g} s"),
        "huppert_rel_dev_final": (float((xf[-1] - xn_end) / xn_end), "1",
                                  f"(x_f - x_N) / x_N at t = {end:g} s, x_N = {xn_end:.4g} m from the back wall"),
        "huppert_rms_rel_dev": (float(np.sqrt(np.mean(dev ** 2))), "1", f"RMS (x_f - x_N)/x_N over [{t0:g}, {t1:g}] s"),
        "front_growth_exponent": (exponent, "1", f"d log x_f / d log t over [{t0:g}, {t1:g}] s (Huppert: 1/3)"),
        "front_speed_ratio_late_to_early": (float(ratio), "1",
                                            f"mean front speed over [{half:g}, {end:g}] s / over [0.2, {half:g}] s"),
        "reynolds_final": (float(val["reynolds"]), "1", "A / (2 nu t) at the end (Huppert's nose flux / nu)"),
        "slope_ratio_final": (float(val["slope_ratio"]), "1", "(h_N / x_N) / tan(theta) at the end"),
        "bond_final": (s["rho"] * s["g"] * h_n ** 2 / s["gamma"], "1", "rho g h_N^2 / gamma at the end"),
        "thickness_over_capillary_length": (h_n / lc, "1", f"h_N / l_c, l_c = {lc * 1e3:.3g} mm"),
        "thickness_over_spacing": (h_n / s["d"], "1", "h_N / d at the end"),
        "wall_crossings": (float(wall_crossings(ds)), "1", "fluid particles that crossed the plate or a wall"),
    }
