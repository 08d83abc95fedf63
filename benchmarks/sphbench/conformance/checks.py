"""The conformance checks: one function per property a backend must have.

Each check takes a backend instance, runs what it needs on the tiny scenes of
:mod:`.scenes` and returns a one-line summary of what it measured, or raises
:class:`ConformanceError` naming the check and what was wrong.  A check that
does not apply to the backend (e.g. no undeclared module to refuse) raises
:class:`NotApplicable`.

Tolerances are stated next to each check with the reason for them; they are
properties of the method class (pairwise-antisymmetric SPH forces conserve
momentum to round-off, a symmetric scene stays symmetric to round-off), not
fitted to a particular backend.
"""
from __future__ import annotations

import math

import numpy as np

from sphbench.solvers.interface import (FLUID, FRAME_VARIABLES, PHYSICS_MODULES, REQUIRED_FRAME_VARIABLES,
                         STEP_DIAGNOSTICS, TIMING_DIAGNOSTICS, BackendOptionError, RunOutput, SimulationBlowUp,
                         UnsupportedPhysics, check_supported)
from ..dataset import to_dataset
from . import scenes


class ConformanceError(AssertionError):
    """A backend broke a property of the contract; the message starts with the check's name."""

    def __init__(self, check: str, message: str):
        super().__init__(f"{check}: {message}")
        self.check = check


class NotApplicable(Exception):
    """The check has nothing to check on this backend (the message says why)."""


class _Progress:
    """A progress callback that records whether the backend started running."""

    def __init__(self):
        self.calls = 0

    def __call__(self, t, end, message=""):
        self.calls += 1


def _fail(check, message):
    raise ConformanceError(check, message)


def _run(check, backend, scene) -> RunOutput:
    try:
        return backend.run(scene)
    except SimulationBlowUp as exc:
        _fail(check, f"the scene '{scene.case}' blew up: {exc}")
    except Exception as exc:   # the check names what broke instead of a bare traceback
        _fail(check, f"run on scene '{scene.case}' raised {type(exc).__name__}: {exc}")


def _scene_modules(backend) -> set[str]:
    return set(backend.supports) & set(scenes.SCENE_MODULES)


def _fluid_frames(out: RunOutput, scene, var) -> np.ndarray:
    return np.asarray(out.frames[var], dtype=float)[:, scene.kind == FLUID]


# ------------------------------------------------------------------ capabilities

def declared_modules_are_used(backend) -> str:
    """Every declared physics module the kit can exercise changes the result: the
    collapse with all of them on differs from the collapse with that one off
    (a frame variable differs, or is written only with the module on)."""
    name = "declared_modules_are_used"
    mods = _scene_modules(backend)
    if not mods:
        raise NotApplicable("declares no module the kit has a scene for")
    base = _run(name, backend, scenes.collapse(mods))
    found = []
    for m in sorted(mods):
        other = _run(name, backend, scenes.collapse(mods - {m}))
        differs = set(base.frames) != set(other.frames)
        if not differs:
            diffs = [float(np.nanmax(np.abs(np.asarray(base.frames[v], float) - np.asarray(other.frames[v], float))))
                     for v in base.frames if np.shape(base.frames[v]) == np.shape(other.frames[v])]
            differs = bool(diffs) and max(diffs) > 0.0 or any(
                np.shape(base.frames[v]) != np.shape(other.frames[v]) for v in base.frames)
        if not differs:
            _fail(name, f"module '{m}' is declared in supports but the result is identical with it switched off")
        found.append(m)
    untested = sorted(set(backend.supports) - mods)
    return f"used: {', '.join(found)}" + (f" (not exercised by the kit: {', '.join(untested)})" if untested else "")


def undeclared_modules_are_refused(backend) -> str:
    """A scene that needs a module the backend does not declare is refused with
    UnsupportedPhysics, by the harness's check_supported and by ``run`` itself,
    before anything runs (no progress reported)."""
    name = "undeclared_modules_are_refused"
    missing = sorted(set(PHYSICS_MODULES) - set(backend.supports))
    if not missing:
        raise NotApplicable("the backend declares every physics module")
    for m in missing:
        # a module a case may only ask for together with another (solidification needs conduction)
        needs = {"solidification": {"heat_conduction"}}.get(m, set())
        scene = scenes.collapse((_scene_modules(backend) | {"gravity"}) | {m} | needs)
        try:
            check_supported(backend, scene)
        except UnsupportedPhysics:
            pass
        else:
            _fail(name, f"check_supported accepted module '{m}' which is not in supports")
        progress = _Progress()
        try:
            backend.run(scene, progress)
        except UnsupportedPhysics as exc:
            if m not in str(exc):
                _fail(name, f"run refused a scene needing '{m}' but its message does not name it: {exc}")
        except Exception as exc:
            _fail(name, f"run on a scene needing undeclared '{m}' raised {type(exc).__name__} instead of "
                        f"UnsupportedPhysics: {exc}")
        else:
            _fail(name, f"run accepted a scene needing undeclared module '{m}' (it must raise UnsupportedPhysics)")
        if progress.calls:
            _fail(name, f"run started (reported progress) before refusing module '{m}'")
    return f"refused: {', '.join(missing)}"


def unknown_options_are_refused(backend) -> str:
    """An unknown backend option (a case for another version of the backend) is
    refused with BackendOptionError before anything runs."""
    name = "unknown_options_are_refused"
    scene = scenes.collapse(_scene_modules(backend), backend_options={"no_such_option_for_conformance": 1})
    progress = _Progress()
    try:
        backend.run(scene, progress)
    except BackendOptionError as exc:
        if "no_such_option_for_conformance" not in str(exc):
            _fail(name, f"BackendOptionError does not name the unknown option: {exc}")
    except Exception as exc:
        _fail(name, f"an unknown option raised {type(exc).__name__} instead of BackendOptionError: {exc}")
    else:
        _fail(name, "an unknown backend option was accepted silently")
    if progress.calls:
        _fail(name, "run started (reported progress) before refusing the option")
    return "refused with BackendOptionError"


# ------------------------------------------------------------------ output

def output_schema(backend) -> str:
    """Frames: the required variables, each declared in FRAME_VARIABLES (which gives
    its units), shape (frames, particles), finite; frame times = the scene's output
    times (within half a step); diagnostics: ``dt`` and only names declared in
    STEP_DIAGNOSTICS, shape (steps,), at increasing step times; the dataset the
    harness makes of it has units on every variable."""
    name = "output_schema"
    scene = scenes.collapse(_scene_modules(backend))
    out = _run(name, backend, scene)
    n = scene.n_particles
    missing = [v for v in REQUIRED_FRAME_VARIABLES if v not in out.frames]
    if missing:
        _fail(name, f"required frame variable(s) missing: {', '.join(missing)}")
    unknown = [v for v in out.frames if v not in FRAME_VARIABLES]
    if unknown:
        _fail(name, f"frame variable(s) {', '.join(unknown)} not declared in FRAME_VARIABLES (no units)")
    times = np.asarray(out.frame_times, dtype=float)
    expected = np.asarray(scene.output_times, dtype=float)
    for v, arr in out.frames.items():
        if np.shape(arr) != (len(times), n):
            _fail(name, f"frame variable '{v}' has shape {np.shape(arr)}, expected (frames, particles) = "
                        f"({len(times)}, {n})")
        if not np.all(np.isfinite(np.asarray(arr, dtype=float))):
            _fail(name, f"frame variable '{v}' holds non-finite values")
    if "dt" not in out.diagnostics:
        _fail(name, "diagnostic 'dt' (the step of each step) is missing")
    unknown = [v for v in out.diagnostics if v not in STEP_DIAGNOSTICS]
    if unknown:
        _fail(name, f"diagnostic(s) {', '.join(unknown)} not declared in STEP_DIAGNOSTICS (no units)")
    steps = len(out.step_times)
    for v, arr in out.diagnostics.items():
        if np.shape(arr) != (steps,):
            _fail(name, f"diagnostic '{v}' has shape {np.shape(arr)}, expected (steps,) = ({steps},)")
    st = np.asarray(out.step_times, dtype=float)
    if steps == 0 or np.any(np.diff(st) <= 0):
        _fail(name, "step_times must be non-empty and increasing")
    dt = np.asarray(out.diagnostics["dt"], dtype=float)
    if np.any(dt <= 0) or abs(dt.sum() - st[-1]) > 1e-6 * st[-1]:
        _fail(name, f"the steps dt do not add up to the last step time ({dt.sum():.6g} vs {st[-1]:.6g} s)")
    if times.shape != expected.shape or np.any(np.abs(times - expected) > 0.5 * dt.max() * (1 + 1e-9)):
        _fail(name, f"frame times {times.tolist()} are not the scene's output times {expected.tolist()} "
                    f"(within half a step)")
    ds = to_dataset(scene, out, {})           # what a result file will hold
    no_units = [v for v in ds.variables if "units" not in ds[v].attrs]
    if no_units:
        _fail(name, f"dataset variable(s) without units: {', '.join(no_units)}")
    return f"{len(out.frames)} frame variables x {len(times)} frames, {steps} steps, {len(out.diagnostics)} diagnostics"


# ------------------------------------------------------------------ conservation and invariance

def mass_conservation(backend) -> str:
    """No fluid mass is lost or made: every fluid particle is finite and inside the
    scene's bounds in every frame (particle masses are fixed, so the fluid mass is
    their sum), and the fluid's mean reported density stays within 5 % of rho0
    (a backend whose density drifts has lost or made mass through it; water
    columns of a few centimetres compress by well under 1 %)."""
    name = "mass_conservation"
    scene = scenes.collapse(_scene_modules(backend))
    out = _run(name, backend, scene)
    x, y = _fluid_frames(out, scene, "x"), _fluid_frames(out, scene, "y")
    xmin, xmax, ymin, ymax = scene.bounds
    present = np.isfinite(x) & np.isfinite(y) & (x >= xmin) & (x <= xmax) & (y >= ymin) & (y <= ymax)
    m = scene.mass[scene.kind == FLUID]
    m_total = m.sum()
    lost = [(float(out.frame_times[k]), float(1.0 - m[present[k]].sum() / m_total)) for k in range(len(x))
            if not present[k].all()]
    if lost:
        t, frac = lost[0]
        _fail(name, f"{frac:.2%} of the fluid mass is missing (non-finite or outside the domain) at t = {t:g} s")
    rho0 = np.array([scene.materials[i].density for i in scene.material[scene.kind == FLUID]])
    rho = _fluid_frames(out, scene, "rho")
    dev = np.abs((rho / rho0).mean(axis=1) - 1.0)
    if np.any(dev > 0.05):
        k = int(np.argmax(dev))
        _fail(name, f"the fluid's mean density is {dev[k]:.1%} off rho0 at t = {out.frame_times[k]:g} s")
    return f"all {len(m)} fluid particles kept in {len(x)} frames; mean density within {dev.max():.2%} of rho0"


def _momentum(out, scene):
    f = scene.kind == FLUID
    m = scene.mass[f]
    u = np.asarray(out.frames["u"], dtype=float)[:, f]
    v = np.asarray(out.frames["v"], dtype=float)[:, f]
    return np.stack([(m * u).sum(axis=1), (m * v).sum(axis=1)], axis=1), (m * np.hypot(u, v)).sum(axis=1)


def linear_momentum_conservation(backend) -> str:
    """A free patch (no walls, no gravity) with a non-uniform velocity field keeps its
    total momentum: |P(t) - P(0)| <= 1e-9 sum m|v| (pairwise antisymmetric SPH forces
    conserve it to round-off; a one-sided or unpaired force breaks this by orders of magnitude).

    Surface tension is left off: the seed's Laplace-pressure form (eq. 11,
    ``common.surface_tension``) is a force per surface particle, not a pairwise one,
    and conserves momentum only as far as the discrete sum of kappa n over a closed
    surface vanishes (measured on this patch: ~6e-4 of sum m|v|, a property of the
    method, not of a backend)."""
    name = "linear_momentum_conservation"
    mods = _scene_modules(backend) - {"gravity", "surface_tension"}
    scene = scenes.patch(mods)
    out = _run(name, backend, scene)
    p, scale = _momentum(out, scene)
    err = float(np.max(np.hypot(*(p - p[0]).T)) / scale[0])
    moved = np.max(np.abs(_fluid_frames(out, scene, "u")[-1] - scene.velocity[scene.kind == FLUID, 0]))
    if not moved > 0:
        _fail(name, "the velocity field did not change at all: the patch had no internal forces to test")
    if not err <= 1e-9:
        _fail(name, f"total momentum changed by {err:.3g} of sum m|v| (allowed 1e-9)")
    return f"|dP| / sum m|v| = {err:.2g}"


def galilean_invariance(backend) -> str:
    """The free patch with a uniform velocity V added moves as the same patch carried
    along: x_V(t) - V t = x_0(t) within 1e-6 d for every particle and frame (the
    physics depends on relative positions and velocities only)."""
    name = "galilean_invariance"
    mods = _scene_modules(backend) - {"gravity"}
    V = np.array([0.3, -0.2])
    rest = scenes.patch(mods)
    moving = scenes.patch(mods, velocity=V)
    a = _run(name, backend, rest)
    b = _run(name, backend, moving)
    if not np.allclose(a.frame_times, b.frame_times, rtol=0, atol=1e-12):
        _fail(name, "the moving patch's frames are at other times than the resting one's")
    t = np.asarray(b.frame_times, dtype=float)[:, None]
    f = rest.kind == FLUID
    dx = np.asarray(b.frames["x"], float)[:, f] - V[0] * t - np.asarray(a.frames["x"], float)[:, f]
    dy = np.asarray(b.frames["y"], float)[:, f] - V[1] * t - np.asarray(a.frames["y"], float)[:, f]
    err = float(np.max(np.hypot(dx, dy))) / rest.spacing
    if not err <= 1e-6:
        _fail(name, f"the moving patch differs from the resting one carried along by {err:.3g} d (allowed 1e-6 d)")
    return f"max deviation {err:.2g} d"


def mirror_symmetry(backend) -> str:
    """A column centred on x = 0 collapsing both ways in a symmetric tank stays mirror
    symmetric: x(-) = -x(+), y(-) = y(+), u(-) = -u(+) within 1e-6 d (1e-6 d per
    frame interval for u), and it did move (more than d/4)."""
    name = "mirror_symmetry"
    scene = scenes.collapse(_scene_modules(backend))
    out = _run(name, backend, scene)
    j = scenes.mirror_partners(scene)
    x = np.asarray(out.frames["x"], float)
    y = np.asarray(out.frames["y"], float)
    u = np.asarray(out.frames["u"], float)
    f = scene.kind == FLUID
    moved = np.max(np.hypot(x[-1] - scene.position[:, 0], y[-1] - scene.position[:, 1])[f])
    if not moved > 0.25 * scene.spacing:
        _fail(name, f"the column hardly moved ({moved / scene.spacing:.3g} d): nothing to compare")
    d = scene.spacing
    interval = float(np.diff(scene.output_times).min())
    err_pos = float(max(np.max(np.abs(x + x[:, j])), np.max(np.abs(y - y[:, j])))) / d
    err_u = float(np.max(np.abs(u + u[:, j]))) * interval / d
    if not (err_pos <= 1e-6 and err_u <= 1e-6):
        _fail(name, f"mirror images differ by {err_pos:.3g} d in position, {err_u:.3g} d per frame interval "
                    "in velocity (allowed 1e-6)")
    return f"max asymmetry {max(err_pos, err_u):.2g} d"


def determinism(backend) -> str:
    """The same scene run twice gives bitwise the same frames and diagnostics (on one
    machine, one process), except the diagnostics that are wall-clock times
    (``interface.TIMING_DIAGNOSTICS``)."""
    name = "determinism"
    a = _run(name, backend, scenes.collapse(_scene_modules(backend)))
    b = _run(name, backend, scenes.collapse(_scene_modules(backend)))
    for v in a.frames:
        if v not in b.frames or not np.array_equal(np.asarray(a.frames[v]), np.asarray(b.frames[v]), equal_nan=True):
            _fail(name, f"frame variable '{v}' differs between two runs of the same scene")
    for v in a.diagnostics:
        if v in TIMING_DIAGNOSTICS:
            continue
        if v not in b.diagnostics or not np.array_equal(np.asarray(a.diagnostics[v]), np.asarray(b.diagnostics[v]),
                                                        equal_nan=True):
            _fail(name, f"diagnostic '{v}' differs between two runs of the same scene")
    return "bitwise identical"


# ------------------------------------------------------------------ failure

def blow_up_is_reported(backend) -> str:
    """A patch thrown out of the domain (falling at 1 m/s with nothing below it) ends
    in SimulationBlowUp, with ``partial`` holding the frames computed before (at
    least the first), at the first output times, finite, and ``time`` set."""
    name = "blow_up_is_reported"
    mods = _scene_modules(backend) & {"gravity", "viscosity", "free_surface"}
    scene = scenes.patch(mods | ({"gravity"} & set(backend.supports)), velocity=(0.0, -1.0), internal=False,
                         end=0.1, interval=0.005)
    try:
        out = backend.run(scene)
    except SimulationBlowUp as exc:
        part = exc.partial
        if part is None or not isinstance(part, RunOutput):
            _fail(name, "SimulationBlowUp carries no partial RunOutput")
        nf = len(part.frame_times)
        if nf < 1:
            _fail(name, "the partial result holds no frame")
        # the frames before the failure are at the first output times; a last frame may
        # hold the state when the failure was detected
        kept = np.asarray(part.frame_times, dtype=float)
        half = 0.5 * float(np.max(part.diagnostics["dt"])) if len(part.diagnostics.get("dt", [])) else 0.0
        if not np.allclose(kept[:nf - 1], np.asarray(scene.output_times)[:nf - 1], rtol=0, atol=half + 1e-12) \
                or (exc.time is not None and kept[-1] > exc.time + half + 1e-12):
            _fail(name, f"the partial frames at {kept.tolist()} s are not the output times before the failure")
        for v in REQUIRED_FRAME_VARIABLES:
            if v not in part.frames or np.shape(part.frames[v])[0] != nf:
                _fail(name, f"the partial result lacks frame variable '{v}' for its {nf} frames")
        if not np.all(np.isfinite(np.asarray(part.frames["x"], float))):
            _fail(name, "the partial frames hold non-finite positions")
        if exc.time is None or not math.isfinite(exc.time):
            _fail(name, "SimulationBlowUp.time (when the failure was detected) is not set")
        return f"SimulationBlowUp at t = {exc.time:.3g} s with {nf} frames kept: {exc}"
    except Exception as exc:
        _fail(name, f"the run failed with {type(exc).__name__} instead of SimulationBlowUp: {exc}")
    _fail(name, f"a patch falling out of the domain bounds ran to the end without SimulationBlowUp "
                f"(final lowest y {np.min(out.frames['y'][-1]):.3g} m, bounds {scene.bounds})")


#: every check, in the order they are run
CHECKS = {
    f.__name__: f for f in (
        declared_modules_are_used, undeclared_modules_are_refused, unknown_options_are_refused,
        output_schema, mass_conservation, linear_momentum_conservation, galilean_invariance,
        mirror_symmetry, determinism, blow_up_is_reported,
    )
}
