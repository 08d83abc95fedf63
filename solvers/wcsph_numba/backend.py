"""``wcsph-numba``: weakly compressible SPH (Monaghan 1994) with delta-SPH density
diffusion, numba.

A genuinely different method from ``isph-numba``: the pressure comes from the
density through an equation of state (Tait, artificial sound speed c0), the
density from the continuity equation, and there is no correction loop; the
time step is explicit and adaptive.  Kernel, neighbour search, pressure
gradient, Morris viscosity, walls (Adami et al. 2012), free-surface detection,
gravity ramp and step checks are the same code as ``isph-numba``'s, from
``sphbench.solvers.common``; the loop is in ``stepper``.

Choices a case cannot see (documented for reviewers):

* **Sound speed.**  c0 = ``sound_speed_factor`` x U, U = ``expected_max_speed`` if
  given, else sqrt(2 |g| H) with H the fluid's extent along g, or the largest
  initial fluid speed if that is larger (measured against the walls; a scene
  without walls measures it against the fluid's centre-of-mass velocity, so
  that c0 does not depend on the frame).  A scene with neither gravity nor
  motion has no speed scale: it must give ``expected_max_speed`` or ``sound_speed``.
* **Time step.**  Adaptive (see ``stepper``); the case's ``numerics.dt`` (the
  fixed step of ``isph-numba``) is used as an upper bound only.  The binding
  criterion is reported (``binding_dt_criterion``, the most frequent one; the
  share of each as ``dt_binding_share_*``) and every step's dt is in the
  ``dt`` diagnostic.
* **Output frames** are taken exactly at the scene's output times: the step
  before an output time is shortened to land on it (no interpolation).
* **Free surface.**  WCSPH needs no surface detection (p = 0 where rho = rho0
  comes from the equation of state); with ``free_surface`` on, surface
  particles are detected (centroid offset, as in ``isph-numba``) at every frame
  and reported as ``is_surface``.  Without it no ``is_surface`` is written.
* **Pressure gradient.**  Thomas-Couchman kernel gradient (no pairing instability
  under the compressive pressure of WCSPH at h = 2d; with M4 rows pair up and
  particles creep towards the walls), divided by its second moment on the initial
  lattice (0.992 at h = 2d: its normalisation is the continuum's).  Without that
  the pressure force is 0.8 % weak and a resting column's pressure grows 0.8 % too
  fast with depth (hydrostatic, a/dx = 10: +1.1 % of rho g H at the bottom).
* **Walls hold the fluid by a contact pressure** (``wall_contact``, 0.4 d, the same
  constraint as ``isph-numba``'s, ``common/wall_contact.py``): where the wall's share of a
  fluid particle's density exceeds its value 0.4 d off the face, the excess acts as a
  pressure of the equation of state, c0^2 rho0 C, along the wall's density gradient.  The
  Adami wall repels only through pressure, and a thin film or a stretched layer at p <= 0 has
  none: without the contact, on the dam break at a/dx = 20, 131 fluid particles crept below
  the floor by t = 0.5 s (at 0.02-0.06 m/s, mostly in the layer left at the back wall);
  clipping the wall pressure at 0 (Hughes & Graham 2010) changed nothing (134), and also
  dropping the fluid's tension in fluid-wall pairs made it worse (130, and a 30 % density
  error).  With it: none (front RMS 0.0911 against 0.0918 with the old safety net); at 0.5 d
  it also pushed a resting tank's bottom row (hydrostatic at 20: pressure error 0.38 ->
  0.58 %; at 0.4 d 0.37 %).  Its force on the fluid is the ``wall_contact_force_*``
  diagnostic.  The old **safety net** (``wall_clearance``, off by default: a particle closer
  than that to a face put back there, ``walls.keep_off_wall_faces``, its velocity into the
  wall removed, ``walls.stop_velocity_into_walls``) stays an option, counted in
  ``wall_guard_moves``.
* **Surface tension** is implemented but **not declared** by ``wcsph-numba``:
  it is not validated on the drop cases (a drop at rest has no gravity and no
  motion, so no speed scale for c0, and main's default capillary force for
  isph-numba is now the kernel-gradient form, which this backend does not have),
  and a declared module is run by the benchmark matrix on every case that needs
  it.  :class:`WCSPHNumbaSurfaceTension` (not registered) declares it; it passes
  the conformance kit and the slope test (tests/test_wcsph_cases.py).  It is the
  Laplace-pressure force of
  ``common.surface_tension`` (the same module as ``isph-numba``'s: outermost
  surface layer, circle fit, a_i = -gamma kappa l_i n / m_i), evaluated with the
  other rates at both stages of every step; the capillary limit
  0.25 sqrt(rho h^3 / (2 pi gamma)) joins the time-step criteria.
* **Density.**  Fluid starts at rho0; ``numerics.density_tolerance`` (a
  correction-loop tolerance) is not used.
"""
from __future__ import annotations

import math
import time

import numpy as np

from ..common.equation_of_state import TAIT_GAMMA, artificial_sound_speed, free_fall_speed
from ..common.free_surface import centroid_offset, flag_surface
from ..common.neighbours import build_list, cell_order
from ..common.phase_clock import PhaseClock
from ..common.pressure_gradient import lattice_gradient_moment
from ..interface import (FLUID, WALL, Backend, BackendOptionError, RunOutput, Scene,
                         SimulationBlowUp, check_supported, stop_requested)
from ..common.step_checks import STATUS_LEFT_DOMAIN, STATUS_NONFINITE, EnergyBudget, offending_particles
from ..common.surface_tension import MODE_LAYER, capillary_dt_limit, capillary_work
from . import stepper
from .state import PHASES, Particles, StepSettings, grown, step_log

VERSION = "0.1.0"
_DIFFUSION = {"antuono": stepper.DIFFUSION_ANTUONO, "molteni": stepper.DIFFUSION_MOLTENI,
              "off": stepper.DIFFUSION_OFF}

_GRAD_MODES = {"m4": 0, "thomas-couchman": 1}

_CRITERIA = {STATUS_NONFINITE: "non-finite", STATUS_LEFT_DOMAIN: "left-domain",
             stepper.STATUS_DT_COLLAPSED: "dt-collapsed", stepper.STATUS_DENSITY_CAP: "density-cap"}
_STATUS_TEXT = {
    STATUS_NONFINITE: "non-finite position or velocity",
    STATUS_LEFT_DOMAIN: "a fluid particle left the domain bounds",
    stepper.STATUS_DT_COLLAPSED: "the adaptive time step collapsed (accelerations out of bounds)",
    stepper.STATUS_DENSITY_CAP: "a fluid particle's density error exceeded the cap (option density_error_cap)",
}


class WCSPHNumba(Backend):
    name = "wcsph-numba"
    version = VERSION
    description = "Weakly compressible SPH: Tait EOS, delta-SPH (Antuono et al. 2010), symplectic adaptive dt, numba"
    supports = frozenset({"gravity", "viscosity", "free_surface"})
    options = {
        "sound_speed_factor": (10.0, "c0 = factor x the expected largest flow speed (> 1)"),
        "expected_max_speed": (None, "the expected largest flow speed U [m/s] (default: sqrt(2 |g| H) or the "
                               "largest initial speed)"),
        "sound_speed": (None, "c0 [m/s] given directly (overrides the two above)"),
        "density_diffusion": ("antuono", "delta-SPH form: 'antuono' (2010, renormalised gradient), "
                              "'molteni' (Molteni & Colagrossi 2009) or 'off'"),
        "pressure_kernel_gradient": ("thomas-couchman", "kernel gradient of the pressure force: 'm4' or "
                                     "'thomas-couchman' (no pairing instability under compression at h = 2d)"),
        "lattice_normalised_gradient": (True, "divide the pressure force by the kernel gradient's second moment on "
                                        "the initial lattice (0.992 for Thomas-Couchman at h = 2d), so that a "
                                        "hydrostatic gradient is balanced exactly there"),
        "delta": (0.1, "delta-SPH coefficient (>= 0; 0.1 usual)"),
        "curvature_fit_radius": (8.0, "surface tension: radius of the circle fit's neighbourhood, in spacings (> 0)"),
        "capillary_net_force": ("keep", "surface tension: 'keep' the fit's net force, or 'remove' it (free liquid "
                                "bodies only: a closed surface has none)"),
        "curvature_smoothing": (1, "surface tension: passes of kernel averaging of the fitted curvature (0 = raw fit)"),
        "wall_contact": (0.4, "wall contact pressure: the equation of state's pressure of the wall's share of a fluid "
                         "particle's density beyond its value this many spacings off the wall face (0 = off; "
                         "common/wall_contact.py)"),
        "wall_clearance": (0.0, "safety net: fluid kept this many spacings off wall faces (0 = off)"),
        "neighbour_skin": (0.5, "Verlet skin in particle spacings (> 0)"),
        "density_error_cap": (0.1, "stop the run (blow-up 'density-cap') when a fluid particle's |rho/rho0 - 1| "
                              "exceeds this: ten times the 1 % a weakly compressible flow is meant to keep (> 0)"),
    }

    def resolved_options(self, scene: Scene) -> dict:
        given = dict(scene.backend_options)
        unknown = sorted(set(given) - set(self.options))
        if unknown:
            raise BackendOptionError(f"unknown option(s) {', '.join(unknown)} for backend '{self.name}'; "
                                     f"allowed: {', '.join(sorted(self.options))}")
        opts = {k: v[0] for k, v in self.options.items()}
        opts.update(given)
        if opts["density_diffusion"] not in _DIFFUSION:
            raise BackendOptionError(f"backend option density_diffusion must be one of {', '.join(_DIFFUSION)}; "
                                     f"got {opts['density_diffusion']!r}")
        if opts["pressure_kernel_gradient"] not in _GRAD_MODES:
            raise BackendOptionError(f"backend option pressure_kernel_gradient must be one of {', '.join(_GRAD_MODES)}; "
                                     f"got {opts['pressure_kernel_gradient']!r}")
        for key, lo, strict, optional in (("sound_speed_factor", 1.0, True, False), ("delta", 0.0, False, False),
                                          ("wall_clearance", 0.0, False, False), ("neighbour_skin", 0.0, True, False),
                                          ("wall_contact", 0.0, False, False),
                                          ("density_error_cap", 0.0, True, False),
                                          ("curvature_fit_radius", 0.0, True, False),
                                          ("expected_max_speed", 0.0, True, True), ("sound_speed", 0.0, True, True)):
            v = opts[key]
            if optional and v is None:
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or not (v > lo if strict else v >= lo):
                raise BackendOptionError(f"backend option {key} must be a number {'>' if strict else '>='} {lo:g}, "
                                         f"got {v!r}")
        for key in ("lattice_normalised_gradient",):
            if not isinstance(opts[key], bool):
                raise BackendOptionError(f"backend option {key} must be true or false, got {opts[key]!r}")
        v = opts["curvature_smoothing"]
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise BackendOptionError(f"backend option curvature_smoothing must be a whole number >= 0, got {v!r}")
        if opts["capillary_net_force"] not in ("keep", "remove"):
            raise BackendOptionError(f"backend option capillary_net_force must be one of keep, remove; "
                                     f"got {opts['capillary_net_force']!r}")
        if "surface_tension" in scene.physics and opts["capillary_net_force"] == "remove" \
                and np.any(scene.kind != FLUID):
            raise BackendOptionError("backend option capillary_net_force = 'remove' holds only for free liquid "
                                     "bodies (a closed surface); this scene has walls, where the net capillary "
                                     "force is the contact-line force: use 'keep'")
        if "surface_tension" in scene.physics:
            missing = sorted({m.name for m in scene.materials if m.surface_tension is None})
            if missing:
                raise BackendOptionError(f"physics module surface_tension needs the surface tension of material(s) "
                                         f"{', '.join(missing)} (materials.toml key surface_tension)")
        opts["sound_speed_m_s"], opts["speed_scale_m_s"] = self._sound_speed(scene, opts)
        return opts

    def _sound_speed(self, scene: Scene, opts: dict) -> tuple[float, float]:
        if opts["sound_speed"] is not None:
            return float(opts["sound_speed"]), float("nan")
        if opts["expected_max_speed"] is not None:
            u = float(opts["expected_max_speed"])
        else:
            fluid = scene.kind == FLUID
            gx, gy = scene.gravity if "gravity" in scene.physics else (0.0, 0.0)
            g = math.hypot(gx, gy)
            u = 0.0
            if g > 0.0 and fluid.any():
                along = scene.position[fluid] @ np.array([gx, gy]) / g
                u = free_fall_speed(g, float(along.max() - along.min()) + scene.spacing)
            v = np.asarray(scene.velocity, dtype=float)[fluid]
            if len(v):
                if not np.any(scene.kind == WALL):      # no walls: the centre-of-mass frame
                    m = scene.mass[fluid]
                    v = v - (m[:, None] * v).sum(axis=0) / m.sum()
                u = max(u, float(np.sqrt((v ** 2).sum(axis=1)).max()))
            if not u > 0.0:
                raise BackendOptionError(
                    f"backend '{self.name}': case '{scene.case}' has neither gravity nor motion, so there is no "
                    "speed to scale the artificial sound speed from; give backend option expected_max_speed "
                    "or sound_speed")
        return artificial_sound_speed(u, opts["sound_speed_factor"]), u

    def compiled_parts(self, scene: Scene) -> frozenset[str]:
        return frozenset({"wcsph-numba:loop-capillary" if "surface_tension" in scene.physics else "wcsph-numba:loop"})

    def estimated_steps(self, scene: Scene) -> int:
        """The steps of the starting time-step limits, as ``run`` computes its first guess
        (the flow speed adds a little to c0 later; accelerations above gravity are not foreseen)."""
        opts = self.resolved_options(scene)
        num = scene.numerics
        hk = scene.hk
        fluid = set(scene.material[scene.kind == FLUID].tolist())
        nu = max((scene.materials[m].kinematic_viscosity for m in fluid), default=0.0) if "viscosity" in scene.physics else 0.0
        g = math.hypot(*scene.gravity) if "gravity" in scene.physics else 0.0
        dt_cap = (min(capillary_dt_limit(scene.materials[m].density, scene.materials[m].surface_tension, hk)
                      for m in fluid) if "surface_tension" in scene.physics else math.inf)
        dt, _ = stepper.stable_dt(hk, opts["sound_speed_m_s"], 0.0, nu, g,
                                  float(num["dt"]) if "dt" in num else math.inf, dt_cap)
        return max(int(math.ceil(scene.end_time / dt - 1e-9)), 1)

    def run(self, scene: Scene, progress=None) -> RunOutput:
        check_supported(self, scene)
        opts = self.resolved_options(scene)
        num = scene.numerics
        d = scene.spacing
        hk = scene.hk
        dt_max = float(num["dt"]) if "dt" in num else math.inf
        skin = float(opts["neighbour_skin"]) * d
        ramp = float(num.get("gravity_ramp_time", 0.0))
        thr = float(num.get("surface_threshold", 0.15)) * d
        c0 = opts["sound_speed_m_s"]
        clock = PhaseClock()

        order = cell_order(np.ascontiguousarray(scene.position, dtype=np.float64), 2.0 * hk + skin)
        inv = np.empty_like(order)
        inv[order] = np.arange(len(order))
        kind = np.ascontiguousarray(scene.kind[order], dtype=np.int8)
        vel = np.ascontiguousarray(scene.velocity[order], dtype=np.float64)
        vel[kind != FLUID] = 0.0
        mat = scene.material[order]
        rho0 = np.array([scene.materials[m].density for m in mat], dtype=np.float64)
        nu = np.array([scene.materials[m].kinematic_viscosity for m in mat], dtype=np.float64)
        viscous = "viscosity" in scene.physics
        n = len(order)
        parts = Particles(pos=np.ascontiguousarray(scene.position[order], dtype=np.float64), vel=vel,
                          mass=np.ascontiguousarray(scene.mass[order], dtype=np.float64), kind=kind, rho0=rho0,
                          b=rho0 * c0 * c0 / TAIT_GAMMA, mu=rho0 * nu if viscous else np.zeros_like(rho0),
                          rho=rho0.copy(), p=np.zeros(n))
        pos, rho, p = parts.pos, parts.rho, parts.p
        nu_max = float(nu[kind == FLUID].max()) if viscous and np.any(kind == FLUID) else 0.0
        gx, gy = scene.gravity if "gravity" in scene.physics else (0.0, 0.0)
        surface_on = "free_surface" in scene.physics
        grad_mode = _GRAD_MODES[opts["pressure_kernel_gradient"]]
        pressure_scale = 1.0 / lattice_gradient_moment(d, hk, grad_mode) if opts["lattice_normalised_gradient"] else 1.0
        # surface tension (allocated and computed only when the case asks for it): the
        # fitted Laplace pressure on the outermost layer (common.surface_tension, 'layer')
        tension = "surface_tension" in scene.physics
        gamma = np.array([scene.materials[m].surface_tension for m in mat], dtype=np.float64) if tension else None
        cap = capillary_work(tension, n, gamma, mode=MODE_LAYER, threshold=thr,
                             fit_radius=float(opts["curvature_fit_radius"]) * d,
                             smoothing=int(opts["curvature_smoothing"]),
                             balance=opts["capillary_net_force"] == "remove")
        dt_capillary = (min(capillary_dt_limit(r, g_, hk) for r, g_ in set(zip(rho0.tolist(), gamma.tolist())))
                        if tension else math.inf)
        # diagnostics sized for the run at the CFL step with a flow at the expected speed;
        # grown between output intervals when the run takes more steps
        dt_guess, _ = stepper.stable_dt(hk, c0, 0.0, nu_max, math.hypot(gx, gy), dt_max, dt_capillary)
        settings = StepSettings(
            dt_max=dt_max, dt_min=1e-6 * dt_guess, gx=float(gx), gy=float(gy), gravity_ramp=ramp, hk=hk, skin=skin,
            c0=c0, nu_max=nu_max, viscous=viscous, diffusion=_DIFFUSION[opts["density_diffusion"]],
            delta=float(opts["delta"]), grad_mode=grad_mode, pressure_scale=pressure_scale, dt_capillary=dt_capillary,
            faces=np.array([[*w.start, *w.end, *w.normal] for w in scene.walls], dtype=np.float64).reshape(-1, 6),
            contact=float(opts["wall_contact"]) * d,
            clearance=float(opts["wall_clearance"]) * d, wall_depth=float(num.get("wall_layers", 4)) * d,
            bounds=np.array(scene.bounds, dtype=np.float64), density_cap=float(opts["density_error_cap"]))
        nl = build_list(pos, kind, 2.0 * hk + skin)
        log = step_log(int(scene.end_time / dt_guess * 1.5) + 16)
        names = (["x", "y", "u", "v", "p", "rho"] + (["is_surface"] if surface_on else [])
                 + (["curvature"] if tension else []))
        frames: dict[str, list] = {k: [] for k in names}
        frame_times: list[float] = []
        offset = np.zeros(n)
        surf = np.zeros(n, dtype=np.int8)

        def surface_flags(nl):
            centroid_offset(pos, nl.fluid, nl.start, nl.index, hk, offset)
            flag_surface(offset, kind, thr, surf)

        def take_frame(t, nl):
            frame_times.append(t)
            frames["x"].append(pos[inv, 0].copy())
            frames["y"].append(pos[inv, 1].copy())
            frames["u"].append(vel[inv, 0].copy())
            frames["v"].append(vel[inv, 1].copy())
            frames["p"].append(p[inv].copy())
            frames["rho"].append(rho[inv].copy())
            if surface_on:
                surface_flags(nl)
                frames["is_surface"].append(surf[inv].astype(np.int8))
            if tension:        # the curvature of the last rates evaluation (the step's midpoint)
                frames["curvature"].append(cap.kappa[inv].copy())

        out_times = [float(x) for x in scene.output_times]
        t = 0.0
        k = 0
        rebuilds = 0
        status = stepper.STATUS_OK
        step_loop = stepper.advance_capillary if cap.on else stepper.advance
        with clock.phase("compilation"):    # compile (or load from the cache): no step is taken
            step_loop(parts, nl, settings, cap, log, 0.0, 0.0, 0)
            if surface_on:
                surface_flags(nl)
        wall0 = time.perf_counter()
        if out_times and out_times[0] <= 0.0:
            with clock.phase("output"):
                take_frame(0.0, nl)
            out_times = out_times[1:]
        stop = None
        # "kinetic energy growing without a source", checked at each frame
        budget = EnergyBudget(np.asarray(scene.position, dtype=np.float64)[order],
                              np.asarray(scene.velocity, dtype=np.float64)[order], parts.mass, kind == FLUID,
                              (gx, gy), tension)
        energy_broken = False
        for t_out in out_times:
            while t < t_out and status == stepper.STATUS_OK:
                if k >= len(log.time) - 1:
                    log = grown(log)
                status, t, k, nl, nr = step_loop(parts, nl, settings, cap, log, t, t_out, k)
                rebuilds += nr
            if status != stepper.STATUS_OK:
                break      # the frames so far (all at output times) are the partial result
            with clock.phase("output"):
                take_frame(t_out, nl)
            if budget.broken(pos, vel):
                energy_broken = True
                break
            stop = stop_requested(progress, t, scene.end_time, f"{k} steps, dt {log.dt[k - 1]:.3g} s" if k else "")
            if stop is not None:
                break
        wall_time = time.perf_counter() - wall0
        clock.add_compiled(PHASES, log.phase_ns)
        out = self._output(frame_times, frames, log, k)
        nfluid = int(np.count_nonzero(kind == FLUID))
        codes = log.binding[:k]
        share = {name: float(np.mean(codes == i)) if k else 0.0 for i, name in enumerate(stepper.DT_CRITERIA)}
        physical = {name: s for name, s in share.items() if name != "output_time"}
        out.info.update({
            "steps": k,
            "solver_wall_time_s": wall_time,
            "particle_steps_per_s": n * k / wall_time if wall_time > 0 else float("nan"),
            "fluid_particle_steps_per_s": nfluid * k / wall_time if wall_time > 0 else float("nan"),
            "neighbour_rebuilds": rebuilds,
            "wall_guard_moves_total": int(log.guard_moves[:k].sum()),
            "wall_contact_pushes_per_step_max": int(log.contact_pushes[:k].max()) if k else 0,
            "kernel_scale_m": hk,
            "support_radius_m": 2 * hk,
            "sound_speed_m_s": c0,
            # no artificial viscosity in this backend (delta-SPH diffuses density, not momentum):
            # recorded so that every result states the numerical viscosity it carries
            "artificial_viscosity_m2_s": 0.0,
            "artificial_to_physical_viscosity": 0.0,
            "pressure_force_scale": pressure_scale,
            "speed_scale_m_s": opts["speed_scale_m_s"],
            "max_mach_number": float(log.max_speed[:k].max()) / c0 if k else 0.0,
            "max_density_error": float(log.max_error[:k].max()) if k else 0.0,
            "mean_dt_s": float(log.dt[:k].mean()) if k else float("nan"),
            "min_dt_s": float(log.dt[:k].min()) if k else float("nan"),
            "binding_dt_criterion": max(physical, key=physical.get) if k else "none",
            **{f"dt_binding_share_{name}": s for name, s in share.items()},
            **clock.info(wall_time),
            **{f"option_{key}": ("none" if val is None else val) for key, val in opts.items()},
        })
        if status != stepper.STATUS_OK:
            criterion = _CRITERIA[status]
            count = offending_particles(criterion, pos, vel, kind == FLUID, scene.bounds)
            raise SimulationBlowUp(
                f"{self.name}: {_STATUS_TEXT[status]} at t = {t:.6g} s (step {k}; "
                f"max density error {log.max_error[k - 1] if k else 0.0:.3g}, c0 = {c0:.3g} m/s"
                + (f"; {count} fluid particles" if count is not None else "") + ")",
                partial=out, time=t, criterion=criterion, step=k, particles=count)
        if energy_broken:
            raise budget.blow_up(self.name, pos, vel, t, k, out)
        if stop is not None:
            raise stop.with_partial(out)
        return out

    @staticmethod
    def _output(frame_times, frames, log, k) -> RunOutput:
        return RunOutput(
            frame_times=np.array(frame_times),
            frames={key: np.array(val) for key, val in frames.items()},
            step_times=log.time[:k].copy(),
            diagnostics={
                "dt": log.dt[:k].copy(),
                "max_density_error": log.max_error[:k].copy(),
                "kinetic_energy": log.kinetic_energy[:k].copy(),
                "max_speed": log.max_speed[:k].copy(),
                "wall_guard_moves": log.guard_moves[:k].copy(),
                "wall_contact_pushes": log.contact_pushes[:k].copy(),
                "wall_contact_force_x": log.contact_force_x[:k].copy(),
                "wall_contact_force_y": log.contact_force_y[:k].copy(),
            },
        )


class WCSPHNumbaSurfaceTension(WCSPHNumba):
    """wcsph-numba with ``surface_tension`` declared (not registered: see the module notes)."""

    name = "wcsph-numba-surface-tension"
    supports = WCSPHNumba.supports | {"surface_tension"}
