"""A 2D sessile drop under surface tension alone on a flat wall at y = 0, against
Young-Laplace for its circular cap and Young's contact angle of a neutral wall
(:mod:`sphbench.reference_data.sessile_cap`).

Per output frame, from the fluid particles:
  height h      the highest particle within one spacing of the drop's axis (the mean x), + d/2
  half-width a  half the span of the bottom row (particles below 1.5 d), + d/2
  (the d/2: a lattice's outer particles sit half a spacing inside its boundary)
  R = (a^2 + h^2) / (2 h); contact angle from cos(theta) = (R - h) / R
  interior pressure: mean pressure of the fluid particles within min(R, h)/3 of (x_axis, h/2)

Metrics (means over the ``window`` frames unless stated)
  pressure_jump_rel_error   (p_interior - gamma/R) / (gamma/R), signed
  contact_angle_deg         theta
  contact_angle_error_deg   theta - 90 (a neutral wall: Young's equilibrium angle)
  contact_angle_drift_deg   theta at the window's end minus theta at its start
  spurious_speed_max        max fluid speed over the window [m/s]
  spurious_capillary_number mu u_max / gamma
  wall_crossings            fluid particles behind the wall face at any frame
"""
from __future__ import annotations


import numpy as np

from sphbench.reference_data import sessile_cap as ref

from .common import fluid, speeds, wall_crossings, window
from ..dataset import run_materials

PARAMETERS = {
    "window": "[t0, t1] in s: the frames of the statistics (default: the second half of the run)",
}

#: the metrics ``compute`` returns (the union over its variants; the runner refuses others)
NAMES = frozenset({
    "cap_radius_final_m",
    "contact_angle_deg",
    "contact_angle_drift_deg",
    "contact_angle_error_deg",
    "pressure_jump_rel_error",
    "spurious_capillary_number",
    "spurious_speed_max",
    "wall_crossings",
})



def cap(x: np.ndarray, y: np.ndarray, d: float) -> tuple[float, float, float]:
    """(half-width a, height h, x of the axis) of one frame's drop."""
    xa = float(x.mean())
    h = float(y[np.abs(x - xa) < d].max()) + 0.5 * d
    base = x[y < 1.5 * d]
    a = 0.5 * float(base.max() - base.min()) + 0.5 * d
    return a, h, xa


def frame_series(f, d: float, gamma: float) -> tuple[np.ndarray, np.ndarray]:
    """Per frame of the fluid dataset ``f``: (interior pressure R / gamma, contact angle [degree])."""
    x, y, p = f["x"].values, f["y"].values, f["p"].values
    ratio, angle = np.empty(x.shape[0]), np.empty(x.shape[0])
    for k in range(x.shape[0]):
        a, h, xa = cap(x[k], y[k], d)
        R = ref.cap_radius(a, h)
        near = np.hypot(x[k] - xa, y[k] - 0.5 * h) < min(R, h) / 3.0
        ratio[k] = float(p[k][near].mean()) * R / gamma
        angle[k] = ref.contact_angle_deg(a, h)
    return ratio, angle


def compute(ds, run) -> dict[str, tuple[float, str, str]]:
    d = float(ds.attrs["spacing_m"])
    mat = run_materials(ds)[0]
    gamma, rho, nu = float(mat.surface_tension), float(mat.density), float(mat.kinematic_viscosity)
    end = float(ds["time"].values[-1])
    t0, t1 = run.case.metrics.get("window", [0.5 * end, end])
    w = fluid(window(ds, t0, t1))
    if w.sizes["time"] == 0:
        raise ValueError(f"metrics window [{t0}, {t1}] s holds no output frame")
    ratio, angles = frame_series(w, d, gamma)
    errors = ratio - 1.0
    xw, yw = w["x"].values, w["y"].values
    umax = float(speeds(window(ds, t0, t1)).max())
    theta_e = ref.neutral_contact_angle_deg()
    a_end, h_end, _ = cap(xw[-1], yw[-1], d)
    return {
        "pressure_jump_rel_error": (float(np.mean(errors)), "1", f"(interior pressure - gamma/R) / (gamma/R), R the "
                                    f"cap's radius frame by frame, over [{t0:g}, {t1:g}] s"),
        "contact_angle_deg": (float(np.mean(angles)), "degree", "contact angle of the circular cap through the "
                              "drop's height and base"),
        "contact_angle_error_deg": (float(np.mean(angles)) - theta_e, "degree",
                                    f"contact angle - {theta_e:g} (Young's angle of a neutral wall)"),
        "contact_angle_drift_deg": (float(angles[-1] - angles[0]), "degree", "contact angle change over the window"),
        "cap_radius_final_m": (ref.cap_radius(a_end, h_end), "m", "cap radius at the last frame"),
        "spurious_speed_max": (umax, "m s-1", "largest fluid speed over the window (exact: 0)"),
        "spurious_capillary_number": (rho * nu * umax / gamma, "1", "mu u_max / gamma"),
        "wall_crossings": (float(wall_crossings(ds)), "1", "fluid particles that crossed the wall face"),
    }
