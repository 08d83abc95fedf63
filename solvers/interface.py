"""The backend contract: what the harness hands a solver and what it gets back.

A backend is any object with

* ``name`` (str), ``version`` (str), ``description`` (str);
* ``supports``: the physics modules it implements (a frozenset of names from
  :data:`PHYSICS_MODULES`);
* ``options``: a mapping of the backend-specific options it accepts
  (``name -> (default, description)``), validated by the harness;
* ``run(scene, progress=None) -> RunOutput``.

The harness resolves a case file into a :class:`Scene` (particle arrays,
materials, switched-on physics, numerics, output schedule), refuses the run
before it starts when ``scene.physics - backend.supports`` is not empty, calls
``run`` and turns the :class:`RunOutput` into an ``xarray.Dataset``
(``sphbench.dataset``).  A backend never writes files, computes metrics or
knows about case files.  ``run`` itself also refuses, before running, a scene
needing a module it does not declare (:func:`check_supported`) and an unknown
option (:func:`resolve_options`): it may be called without the harness.
``sphbench.conformance`` (``sphbench check NAME``) checks all of this.

Units are SI throughout: metres, seconds, kilograms, pascals, kelvin.
Everything here is 2D (per unit depth): masses are kg/m, densities kg/m^3.
"""
from __future__ import annotations

import math

from dataclasses import dataclass, field
from typing import Callable, Mapping

import numpy as np

#: Physics modules a case may switch on.  Pressure/incompressibility and the
#: wall boundary are part of every backend and are not listed.
PHYSICS_MODULES = {
    "gravity": "uniform body force g",
    "viscosity": "laminar (Morris 1997) viscous term of the momentum equation",
    "free_surface": "surface particles detected and treated as a free surface",
    "surface_tension": "Laplace-pressure surface tension on surface particles",
    "heat_conduction": "SPH heat conduction (seed eq. 3)",
    "solidification": "enthalpy phase change; frozen particles stop moving",
}

#: Particle kinds.
FLUID = 0
WALL = 1

#: Variables a backend may put into its frames, with their units and meaning.
#: ``x``, ``y``, ``u``, ``v``, ``p``, ``rho`` are required of every backend.
FRAME_VARIABLES = {
    "x": ("m", "x position"),
    "y": ("m", "y position"),
    "u": ("m s-1", "x velocity"),
    "v": ("m s-1", "y velocity"),
    "p": ("Pa", "physical pressure (gauge, 0 at the free surface)"),
    "rho": ("kg m-3", "density used by the solver"),
    "is_surface": ("1", "1 where the particle is flagged as free surface"),
    "curvature": ("m-1", "signed curvature of the surface layer fitted for surface tension (> 0 convex; 0 off the surface)"),
    "temperature": ("K", "temperature"),
    "liquid_fraction": ("1", "liquid mass fraction (1 liquid, 0 frozen)"),
}
REQUIRED_FRAME_VARIABLES = ("x", "y", "u", "v", "p", "rho")

#: Per-step diagnostics, with units.  ``dt`` is required of every backend.
STEP_DIAGNOSTICS = {
    "dt": ("s", "time step"),
    "correction_iterations": ("1", "density-correction iterations in the step"),
    "max_density_error": ("1", "max |rho - rho0| / rho0 of fluid particles after the step"),
    "pressure_iterations": ("1", "iterations of the step's pressure Poisson solve (projection backends)"),
    "pressure_solve_time": ("s", "wall time of the step's pressure Poisson solve (projection backends)"),
    "correction_converged": ("1", "1 if the step's pressure solve met its tolerance, 0 if it stopped at its iteration limit"),
    "kinetic_energy": ("J m-1", "kinetic energy of the fluid per unit depth"),
    "max_speed": ("m s-1", "largest fluid particle speed"),
    "wall_guard_moves": ("1", "fluid particles the wall safety net moved off a wall face in the step"),
    "wall_contact_moves": ("1", "wall-contact projections of fluid particles in the step (all correction passes)"),
    "wall_contact_impulse_x": ("kg s-1", "x-momentum per metre of depth the wall contact gave the fluid in the step"),
    "wall_contact_impulse_y": ("kg s-1", "y-momentum per metre of depth the wall contact gave the fluid in the step"),
    "particle_shift_max": ("m", "the largest particle shift of the step (particle shifting; 0 when off)"),
    "wall_contact_pushes": ("1", "fluid particles the wall contact pressure pushed (the step's mid-step rates)"),
    "wall_contact_force_x": ("N m-1", "x-force per metre of depth of the wall contact pressure on the fluid"),
    "wall_contact_force_y": ("N m-1", "y-force per metre of depth of the wall contact pressure on the fluid"),
    # thermal runs (heat_conduction on)
    "thermal_energy": ("J m-1", "sensible + latent energy of the conducting particles (enthalpy sum, 0 at the solidus)"),
    "wall_heat_fixed": ("J m-1", "heat conducted in through fixed-temperature walls since t = 0"),
    "wall_heat_insulated": ("J m-1", "heat conducted in through insulated walls since t = 0 (ideally 0)"),
    "energy_imbalance": ("1", "|E(t) - E(0) - wall heat| / max(|wall heat|, |E(t) - E(0)|)"),
    "thermal_substeps": ("1", "explicit conduction sub-steps in the step"),
}


#: The step diagnostics that are wall-clock times, not results: they differ from run to run
#: (the conformance kit's determinism check leaves them out).
TIMING_DIAGNOSTICS = frozenset({"pressure_solve_time"})


@dataclass(frozen=True)
class Material:
    """A material's properties (SI).  ``None`` where a property is not known."""

    name: str
    density: float                      # kg m-3
    kinematic_viscosity: float          # m2 s-1
    surface_tension: float | None = None  # N m-1
    specific_heat: float | None = None    # J kg-1 K-1
    conductivity: float | None = None     # W m-1 K-1
    speed_of_sound: float | None = None   # m s-1
    latent_heat: float | None = None      # J kg-1
    freezing_point: float | None = None   # K
    solid_density: float | None = None    # kg m-3
    solid_specific_heat: float | None = None  # J kg-1 K-1
    solid_conductivity: float | None = None   # W m-1 K-1
    citation: str = ""


@dataclass(frozen=True)
class Wall:
    """A straight wall face, for bookkeeping that does not depend on a backend.

    ``start``/``end`` bound the face; ``normal`` is the unit normal pointing
    into the fluid side.  A fluid particle whose signed distance to the face
    line is negative while its projection lies on the face has crossed it.
    """

    name: str
    start: tuple[float, float]
    end: tuple[float, float]
    normal: tuple[float, float]


@dataclass(frozen=True)
class ResumeState:
    """Where a resumed run starts (``sphbench run --resume``): the state in the last frame of
    an interrupted run of the same scene, in the scene's particle order.
    The scene's own arrays stay those of t = 0 (a backend may derive constants from them,
    as isph-numba's density deficit); the backend continues from ``time`` and outputs only
    the frames after it."""

    time: float                    # s, the last frame kept
    position: np.ndarray           # (N, 2) m
    velocity: np.ndarray           # (N, 2) m s-1
    density: np.ndarray            # (N,) kg m-3, the frame's ``rho``


@dataclass
class Scene:
    """A fully resolved simulation: everything a backend needs, nothing more.

    Arrays have one row per particle (fluid and wall together).
    """

    case: str                      # run identifier, e.g. "dam_break[resolution=40]"
    position: np.ndarray           # (N, 2) m
    velocity: np.ndarray           # (N, 2) m s-1
    mass: np.ndarray               # (N,) kg m-1
    kind: np.ndarray               # (N,) int8, FLUID or WALL
    material: np.ndarray           # (N,) int32 index into ``materials``
    materials: tuple[Material, ...]
    physics: frozenset[str]        # modules switched on
    gravity: tuple[float, float]   # m s-2 (zero when "gravity" is off)
    spacing: float                 # initial particle spacing d, m
    end_time: float                # s
    output_times: np.ndarray       # s, increasing, last == end_time
    numerics: Mapping[str, object]  # generic numerical parameters (see case schema)
    backend_options: Mapping[str, object] = field(default_factory=dict)
    walls: tuple[Wall, ...] = ()
    bounds: tuple[float, float, float, float] = (-np.inf, np.inf, -np.inf, np.inf)
    temperature: np.ndarray | None = None   # (N,) K, when heat is on
    wall_thermal: np.ndarray | None = None  # (N,) int8: 0 insulated, 1 fixed T (wall rows)
    resume: ResumeState | None = None       # continue an interrupted run (see ResumeState)
    kernel_scale: float | None = None       # h_k [m] (support radius 2 h_k), as the scene builder resolved it
    wall_layers: int | None = None          # layers of wall particles the builder laid (None: hand-made scene)

    @property
    def hk(self) -> float:
        """The kernel scale h_k [m]: the builder's; for a hand-made scene, from ``numerics``
        (h = h_factor d; support "2h": h_k = h, "h": h_k = h / 2, as ``common.kernels.kernel_scale``)."""
        if self.kernel_scale is not None:
            return float(self.kernel_scale)
        from .common.kernels import kernel_scale

        return kernel_scale(float(self.numerics["h_factor"]) * self.spacing, str(self.numerics["kernel_support"]))

    @property
    def n_particles(self) -> int:
        return int(self.kind.shape[0])

    @property
    def n_fluid(self) -> int:
        return int(np.count_nonzero(self.kind == FLUID))


@dataclass
class RunOutput:
    """What a backend returns (or attaches to :class:`SimulationBlowUp`).

    ``frames[var]`` has shape (n_frames, N) in the particle order of the
    scene; ``frame_times`` has shape (n_frames,).  ``diagnostics[name]`` has
    shape (n_steps,), sampled at ``step_times`` (the time at the end of each
    step).  ``info`` holds run-level facts (numbers or short strings), e.g.
    ``steps``, ``mean_correction_iterations``, ``binding_dt_criterion``.
    """

    frame_times: np.ndarray
    frames: dict[str, np.ndarray]
    step_times: np.ndarray
    diagnostics: dict[str, np.ndarray]
    info: dict[str, object] = field(default_factory=dict)


class BackendError(Exception):
    """Base class of errors a backend reports on purpose."""


class UnsupportedPhysics(BackendError):
    """The case needs physics the backend does not implement."""


class BackendOptionError(BackendError):
    """A backend option has an unknown name or a value out of range."""


#: What stopped a run that blew up (``SimulationBlowUp.criterion``), typed so that a stability
#: study can say what broke first.
BLOWUP_CRITERIA = {
    "non-finite": "a fluid particle's position or velocity is not finite",
    "left-domain": "a fluid particle left the domain bounds",
    "correction-not-converged": "the density correction did not reach its tolerance within its iteration cap",
    "dt-collapsed": "the adaptive time step fell below its floor",
    "density-cap": "a fluid particle's density error exceeded the backend's cap (the weakly compressible assumption broken)",
    "energy-growth": "the fluid's kinetic and gravitational energy rose above its initial value by more than a margin "
                     "(no source: common.step_checks.EnergyBudget)",
    "external-crash": "an external solver's process died (its exit signal or status is in the message)",
    "interrupted": "the harness asked the run to stop (a signal)",
}


class SimulationBlowUp(BackendError):
    """The simulation became unphysical (non-finite values, particles leaving
    the domain, a correction loop that did not converge).

    ``partial`` holds the frames and diagnostics computed before the failure,
    so nothing computed is lost; ``time`` is when it was detected, ``step`` the
    step, ``criterion`` one of :data:`BLOWUP_CRITERIA` and ``particles`` how many
    fluid particles broke it at that step (None where unknown).
    """

    def __init__(self, message: str, partial: RunOutput | None = None, time: float | None = None,
                 criterion: str | None = None, step: int | None = None, particles: int | None = None):
        super().__init__(message)
        if criterion is not None and criterion not in BLOWUP_CRITERIA:
            raise ValueError(f"unknown blow-up criterion {criterion!r}; known: {', '.join(BLOWUP_CRITERIA)}")
        self.partial = partial
        self.time = time
        self.criterion = criterion
        self.step = step
        self.particles = particles


class RunInterrupted(SimulationBlowUp):
    """The harness asked the run to stop (SIGINT, SIGTERM): raised by the progress
    callback; a backend that catches it (:func:`stop_requested`) raises it again with
    ``partial``, its frames so far, and the harness writes them (``status = "interrupted"``)."""

    def __init__(self, message: str, partial: RunOutput | None = None, time: float | None = None,
                 signum: int | None = None):
        super().__init__(message, partial, time, criterion="interrupted")
        self.signum = signum

    def with_partial(self, partial: RunOutput) -> "RunInterrupted":
        self.partial = partial
        return self


ProgressCallback = Callable[[float, float, str], None]
"""``progress(t, end_time, message)``, called by a backend now and then (at least once per
output frame): it may raise :class:`RunInterrupted` to stop the run."""


def stop_requested(progress: ProgressCallback | None, t: float, end: float, message: str = "") -> RunInterrupted | None:
    """Report progress; returns the :class:`RunInterrupted` the harness raised to stop the
    run (the backend then stops, and raises it ``with_partial`` its output), else None."""
    if progress is None:
        return None
    try:
        progress(t, end, message)
    except RunInterrupted as exc:
        return exc
    return None


class Backend:
    """Base class of backends (optional: any object with the same attributes works).

    What the harness uses, and nothing else: the attributes ``name``, ``version``,
    ``description``, ``supports``, ``options`` and ``follows_case_dt``; the methods ``run``
    (required), ``resolved_options``, ``estimated_steps``, ``compiled_parts`` and
    ``resume_refusal`` (optional: the defaults below).  The harness reaches the optional ones
    through :func:`contract`, so a backend that does not derive from this class gets the
    same defaults."""

    name: str = ""
    version: str = "0"
    description: str = ""
    supports: frozenset[str] = frozenset()
    options: Mapping[str, tuple[object, str]] = {}
    #: whether the case's ``numerics.dt`` sets (or caps) the backend's time step; the
    #: stability study's dt sweeps skip a backend that chooses its own (an external solver).
    #: A method of the case's backend options (a dict) when an option decides it
    follows_case_dt: bool = True
    #: options (``"name"``: any value other than the default) or option values
    #: (``"name=value"``) kept for experiments only, each with the measured reason it is not
    #: the default; ``sphbench backends`` lists them apart and a result made with one names it
    #: (``experimental_options_used``)
    experimental_options: Mapping[str, str] = {}

    def run(self, scene: Scene, progress: ProgressCallback | None = None) -> RunOutput:  # pragma: no cover
        raise NotImplementedError

    def resolved_options(self, scene: Scene) -> dict:
        """The options a run of ``scene`` would use (the defaults, ``scene.backend_options``
        over them), refusing unknown names and bad values with :class:`BackendOptionError`.
        The harness calls it before anything runs, so that an option error costs nothing; a
        backend with values to check overrides it.  The default checks the names only."""
        return resolve_options(self, scene.backend_options)

    def estimated_steps(self, scene: Scene) -> int:
        """Time steps the run of ``scene`` is expected to take (optional): the benchmark
        matrix orders and sizes its runs by particles x steps.  The default assumes
        the case's fixed ``numerics.dt``; a backend with its own time-step rule says better."""
        return max(int(math.ceil(scene.end_time / float(scene.numerics["dt"]) - 1e-9)), 1)

    def compiled_parts(self, scene: Scene) -> frozenset[str]:
        """Names of the compiled pieces a run of ``scene`` needs (optional): ``sphbench
        compile`` does not compile one piece in two processes at once.  The default: one
        piece per set of physics modules."""
        return frozenset({f"{self.name}:{'+'.join(sorted(scene.physics))}"})

    def resume_refusal(self, scene: Scene) -> str | None:
        """Why this backend cannot continue ``scene`` from a :class:`ResumeState` (None when it
        can).  The default refuses: a backend that honours ``scene.resume`` says so."""
        return f"backend '{self.name}' cannot resume a run (it does not read Scene.resume)"


def experimental_used(backend, options: Mapping[str, object]) -> list[str]:
    """The entries of ``backend.experimental_options`` that ``options`` (resolved) set."""
    used = []
    defaults = {k: v[0] for k, v in getattr(backend, "options", {}).items()}
    for entry in getattr(backend, "experimental_options", {}):
        name, _, value = entry.partition("=")
        if name not in options:
            continue
        if (str(options[name]) == value) if value else options[name] != defaults.get(name):
            used.append(entry)
    return used


def contract(backend, method: str):
    """``backend``'s own ``method`` (one of the optional methods of :class:`Backend`), or the
    base class's default bound to it when the backend does not define it."""
    if method not in ("resolved_options", "estimated_steps", "compiled_parts", "resume_refusal"):
        raise ValueError(f"{method!r} is not an optional method of the backend contract")
    own = getattr(backend, method, None)
    if own is not None:
        return own
    return getattr(Backend, method).__get__(backend)


def check_supported(backend, scene: Scene) -> None:
    """Raise :class:`UnsupportedPhysics` if ``scene`` needs what ``backend`` lacks."""
    missing = sorted(set(scene.physics) - set(backend.supports))
    if missing:
        raise UnsupportedPhysics(
            f"backend '{backend.name}' does not support physics module(s) {', '.join(missing)} "
            f"needed by case '{scene.case}' (it supports: {', '.join(sorted(backend.supports)) or 'none'})"
        )


def resolve_options(backend, given: Mapping[str, object]) -> dict[str, object]:
    """Fill defaults into ``given`` and refuse unknown option names."""
    allowed = dict(getattr(backend, "options", {}))
    unknown = sorted(set(given) - set(allowed))
    if unknown:
        raise BackendOptionError(
            f"unknown option(s) {', '.join(unknown)} for backend '{backend.name}'; "
            f"allowed: {', '.join(sorted(allowed)) or 'none'}"
        )
    out = {k: v[0] for k, v in allowed.items()}
    out.update(given)
    return out
