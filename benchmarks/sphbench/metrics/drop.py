"""A 2D drop under surface tension alone (no gravity, no walls), against
Young-Laplace and the Rayleigh/Lamb mode-2 oscillation
(:mod:`sphbench.reference_data.laplace_drop`).

R0 is the radius of the disc of the drop's area, N d^2 (the lattice drop's own
area, not the nominal block size); rho0, gamma, nu are the fluid material's.
The interior pressure is the mean pressure of the fluid particles within
R0 / 2 of the drop's centre of mass, averaged over the frames of the window.

Metrics (``[metrics] kind = "rest"``, a circular drop at rest)
  pressure_jump_rel_error    (<p_interior> - gamma/R0) / (gamma/R0)  (signed)
  pressure_jump_pa           <p_interior> [Pa]
  spurious_speed_max         max fluid speed over the window [m/s], at every step (the per-step
                             max_speed diagnostic) where the backend writes it, else at the frames
  spurious_capillary_number  mu u_max / gamma (the usual measure of spurious currents)
  spurious_speed_rms         RMS fluid speed over the window's frames and particles [m/s]: the
                             background current, without the bursts the max catches
  spurious_capillary_number_rms  mu u_rms / gamma
Metrics (``kind = "oscillation"``, a drop released from an ellipse)
  period_rel_error           (T - T_ref) / T_ref, T from the zero crossings of
                             D(t) = I_xx - I_yy (second moments about the centre of mass),
                             T_ref the damped period 2 pi / sqrt(omega^2 - beta^2)
  period_s                   T [s]
  damping_rate_per_s         beta from the decay of |D| over successive half-periods
  damping_rate_ref_per_s     beta_ref = 4 nu / R0^2 (physical viscosity only)
  oscillation_half_periods   half-periods the period was measured over
Both kinds also report wall_crossings (0: there are no walls) and the mass centre drift.
"""
from __future__ import annotations


import numpy as np

from sphbench.reference_data import laplace_drop as ref

from .common import fluid, speeds, window
from ..dataset import run_materials

PARAMETERS = {
    "kind": "'rest' (pressure jump, spurious currents) or 'oscillation' (mode-2 period)",
    "window": "[t0, t1] in s: the frames of the pressure statistics (kind 'rest'; default: the second half of the run)",
}
PARAMETER_CHOICES = {"kind": ("rest", "oscillation")}     # checked when the case is read

#: the metrics ``compute`` returns (the union over its variants; the runner refuses others)
NAMES = frozenset({
    "centre_drift_over_R0",
    "damping_rate_per_s",
    "damping_rate_ref_per_s",
    "drop_radius_m",
    "initial_deformation",
    "oscillation_half_periods",
    "period_ref_s",
    "period_rel_error",
    "period_s",
    "pressure_jump_pa",
    "pressure_jump_rel_error",
    "spurious_capillary_number",
    "spurious_capillary_number_rms",
    "spurious_speed_max",
    "spurious_speed_rms",
    "wall_crossings",
})



def _material(ds):
    return run_materials(ds)[0]


def _radius(f, d):
    return float(np.sqrt(f.sizes["particle"] * d * d / np.pi))


def deformation(ds) -> tuple[np.ndarray, np.ndarray]:
    """(times, D(t) = I_xx - I_yy per unit mass) of the fluid, about its centre of mass."""
    f = fluid(ds)
    x = f["x"].values
    y = f["y"].values
    xc = x.mean(axis=1, keepdims=True)
    yc = y.mean(axis=1, keepdims=True)
    return ds["time"].values, ((x - xc) ** 2).mean(axis=1) - ((y - yc) ** 2).mean(axis=1)


def zero_crossings(t, s) -> np.ndarray:
    """Times where s changes sign, by linear interpolation."""
    idx = np.flatnonzero(np.sign(s[:-1]) * np.sign(s[1:]) < 0)
    return t[idx] - s[idx] * (t[idx + 1] - t[idx]) / (s[idx + 1] - s[idx])


def _largest_speed(ds, t0: float, t1: float) -> float:
    """The largest fluid speed in [t0, t1] [m s-1]: from the per-step ``max_speed``
    diagnostic where the backend writes one (every step: a burst of a few hundred steps
    between two frames is not missed), else from the frames."""
    if "max_speed" in ds and "step_time" in ds.coords:
        ts = ds["step_time"].values
        sel = (ts >= t0) & (ts <= t1)
        if sel.any():
            return float(np.nanmax(ds["max_speed"].values[sel]))
    return float(speeds(window(ds, t0, t1)).max())


def compute(ds, run) -> dict[str, tuple[float, str, str]]:
    kind = run.case.metrics.get("kind", "rest")
    if kind not in ("rest", "oscillation"):
        raise ValueError(f"[metrics] kind must be 'rest' or 'oscillation', got {kind!r}")
    d = float(ds.attrs["spacing_m"])
    mat = _material(ds)
    gamma, rho, nu = float(mat.surface_tension), float(mat.density), float(mat.kinematic_viscosity)
    f = fluid(ds)
    R0 = _radius(f, d)
    end = float(ds["time"].values[-1])
    t0, t1 = run.case.metrics.get("window", [0.5 * end, end])
    x = f["x"].values
    y = f["y"].values
    drift = float(np.max(np.hypot(x.mean(axis=1) - x[0].mean(), y.mean(axis=1) - y[0].mean()))) / R0
    out = {
        "wall_crossings": (0.0, "1", "fluid particles that crossed a wall (there are none)"),
        "centre_drift_over_R0": (drift, "1", "largest displacement of the centre of mass / R0 (momentum: 0)"),
        "drop_radius_m": (R0, "m", "radius of the disc of the drop's area N d^2"),
    }
    if kind == "rest":
        w = fluid(window(ds, t0, t1))
        if w.sizes["time"] == 0:
            raise ValueError(f"metrics window [{t0}, {t1}] s holds no output frame")
        xw, yw, pw = w["x"].values, w["y"].values, w["p"].values
        r = np.hypot(xw - xw.mean(axis=1, keepdims=True), yw - yw.mean(axis=1, keepdims=True))
        p_in = float(np.mean([pw[k][r[k] < 0.5 * R0].mean() for k in range(pw.shape[0])]))
        dp = ref.pressure_jump(gamma, R0)
        umax = _largest_speed(ds, t0, t1)
        urms = float(np.sqrt(np.mean(speeds(window(ds, t0, t1)) ** 2)))
        out.update({
            "pressure_jump_rel_error": ((p_in - dp) / dp, "1", f"(interior pressure - gamma/R0) / (gamma/R0), "
                                        f"gamma/R0 = {dp:.4g} Pa, over [{t0:g}, {t1:g}] s"),
            "pressure_jump_pa": (p_in, "Pa", "mean pressure within R0/2 of the centre"),
            "spurious_speed_max": (umax, "m s-1", "largest fluid speed over the window, at every step (exact: 0)"),
            "spurious_capillary_number": (rho * nu * umax / gamma, "1", "mu u_max / gamma"),
            "spurious_speed_rms": (urms, "m s-1", "RMS fluid speed over the window's frames and particles (exact: 0)"),
            "spurious_capillary_number_rms": (rho * nu * urms / gamma, "1", "mu u_rms / gamma"),
        })
        return out
    t, D = deformation(ds)
    zc = zero_crossings(t, D)
    if len(zc) < 3:
        raise ValueError(f"the deformation I_xx - I_yy changed sign only {len(zc)} times: no period can be measured "
                         "(run longer, or the drop is overdamped)")
    # period from the mean spacing of the crossings (two per period)
    half = np.diff(zc)
    T = 2.0 * float(np.mean(half))
    Tref = ref.damped_period(gamma, rho, nu, R0)
    # damping: to first order in the amplitude eps, D = 2 R0^2 eps(t) cos(omega t) / 2, so the
    # extremes of |D| over the half-periods decay like exp(-beta t): a log-linear fit
    peaks_t, peaks = [], []
    for a, b in zip(zc[:-1], zc[1:]):
        m = (t > a) & (t < b)
        if np.any(m):
            k = np.argmax(np.abs(D[m]))
            peaks_t.append(t[m][k])
            peaks.append(abs(D[m][k]))
    beta = float(-np.polyfit(peaks_t, np.log(peaks), 1)[0]) if len(peaks) >= 2 else float("nan")
    out.update({
        "period_rel_error": ((T - Tref) / Tref, "1", f"(T - T_ref) / T_ref, T_ref = {Tref:.4g} s "
                             f"(omega^2 = 6 gamma/(rho R0^3), damped by 4 nu/R0^2)"),
        "period_s": (T, "s", "oscillation period of I_xx - I_yy"),
        "period_ref_s": (Tref, "s", "2 pi / sqrt(omega^2 - beta^2)"),
        "damping_rate_per_s": (beta, "s-1", "amplitude decay rate fitted to the half-period extremes of |I_xx - I_yy|"),
        "damping_rate_ref_per_s": (ref.damping_rate(nu, R0), "s-1", "4 nu / R0^2 (physical viscosity)"),
        "oscillation_half_periods": (float(len(half)), "1", "half-periods measured"),
        "initial_deformation": (float(abs(D[0]) / R0 ** 2), "1", "|I_xx - I_yy| / R0^2 at t = 0"),
    })
    return out
