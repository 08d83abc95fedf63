"""``isph-numba``: the reference backend, the seed's incompressible SPH method.

Physics lives in the modules beside this one (``density_correction``,
``stepper``) and in ``sphbench.solvers.common`` (kernel, neighbour search,
density, pressure gradient, viscosity, free surface, walls); this module only
translates a :class:`~sphbench.solvers.interface.Scene` into arrays, drives
the compiled step loop from one output time to the next and collects frames.
"""
from __future__ import annotations

import math
import time

import numpy as np

from ..common.density import shepard_average, summation_density
from ..common.free_surface import centroid_offset, flag_surface
from ..common.step_checks import EnergyBudget, offending_particles
from ..common.neighbours import all_rows, build_list, cell_order
from ..common.phase_clock import PhaseClock
from ..common.surface_tension import (END_FREE, END_NEUTRAL, END_PULL, MODE_KERNEL_GRADIENT, MODE_LAYER,
                                     MODE_SURFACE_ENERGY, Capillary, capillary_dt_limit, capillary_work,
                                     fit_frame_curvature)
from ..common.walls import extrapolate_wall_pressure
from ..interface import (FLUID, WALL, Backend, BackendOptionError, RunOutput, Scene,
                         SimulationBlowUp, check_supported, stop_requested)
from . import stepper, thermal
from .state import PHASES, Particles, StepSettings, step_log
from .variants import VARIANTS, resolve_variant

VERSION = "0.1.0"
_SURFACE_MODES = {"rho0": 0, "interior-mean": 1, "summation": 2}
_GRAD_MODES = {"m4": 0, "thomas-couchman": 1}
_CAP_MODES = {"layer": MODE_LAYER, "kernel-gradient": MODE_KERNEL_GRADIENT, "surface-energy": MODE_SURFACE_ENERGY}
_CHAIN_ENDS = {"pull": END_PULL, "free": END_FREE, "neutral": END_NEUTRAL}
#: forward Euler's viscous stability limit dt <= 0.125 h_k^2 / nu (Morris et al. 1997)
VISCOUS_EULER_LIMIT = 0.125

_CRITERIA = {stepper.STATUS_NONFINITE: "non-finite", stepper.STATUS_NOT_CONVERGED: "correction-not-converged",
             stepper.STATUS_LEFT_DOMAIN: "left-domain"}
_STATUS_TEXT = {
    stepper.STATUS_NONFINITE: "non-finite position or velocity",
    stepper.STATUS_NOT_CONVERGED: "density correction did not reach the tolerance within its iteration cap",
    stepper.STATUS_LEFT_DOMAIN: "a fluid particle left the domain bounds",
}


class ISPHNumba(Backend):
    name = "isph-numba"
    version = VERSION
    description = "Seed method: density homogenisation ISPH (Okaji 2002 / Agawa et al.), numba"
    supports = frozenset({"gravity", "viscosity", "free_surface", "surface_tension", "heat_conduction",
                          "solidification"})
    options = {
        "variant": ("default", f"preset of the options below: {', '.join(VARIANTS)}"),
        "correction": (None, "'one-sided' (compression only) or 'two-sided' density correction"),
        "min_correction_iterations": (None, "correction passes done every step even when within tolerance (0 or more)"),
        "surface_density": (None, "density given to surface particles: 'rho0', 'interior-mean' or 'summation' (their own)"),
        "artificial_viscosity": (None, "Monaghan artificial-viscosity alpha (0 = off)"),
        "deficit_compensation": (None, "add each particle's initial kernel deficit to its constraint density (true/false)"),
        "pressure_kernel_gradient": (None, "kernel gradient of the correction's pressure force: 'm4' or "
                                     "'thomas-couchman' (monotone; no pairing instability at h = 2d)"),
        "pressure_output": (None, "reported pressure: 'particle' (each particle's recovered pressure) or "
                            "'kernel-average' (its Shepard kernel average over fluid and wall neighbours)"),
        "wall_pressure_gravity": (None, "walls add Adami (2012)'s hydrostatic term to the fluid mean (true/false)"),
        "wall_contact": (None, "wall contact constraint: the wall's share of a fluid particle's density may not exceed "
                         "its value this many spacings off the wall face (0 = off; common/wall_contact.py)"),
        "wall_clearance": (None, "safety net: fluid kept this many spacings off wall faces (0 = off)"),
        "particle_shifting": (0.0, "particle shifting (Lind et al. 2012, Skillen et al. 2013): coefficient A of "
                              "D = A h_k |v| dt, applied after the velocity is taken (0 = off; common/particle_shifting.py)"),
        "compression_rate_limit": (None, "under-dense particles may not be compressed beyond the tolerance per step (true/false)"),
        "correction_alpha": (1.0, "fictitious step dt* = alpha h_k / c (stable up to ~1.5 with support 2h)"),
        "max_correction_iterations": (500, "iteration cap; reaching it stops the run with a diagnostic"),
        "time_integrator": (None, "explicit terms: 'jameson-rk4' (the seed's four stages), 'jameson-rk2' (its "
                            "last two, 1/2 and 1), 'euler' (one stage) or 'auto' (four stages where dt is beyond "
                            "Euler's viscous limit 0.125 h_k^2/nu; else two with surface tension, one without: see "
                            "variants.py)"),
        "neighbour_skin": (0.5, "Verlet skin in particle spacings"),
        "curvature_fit_radius": (8.0, "surface tension: radius of the circle fit's neighbourhood, in spacings"),
        "capillary_net_force": ("keep", "surface tension: 'keep' the fit's net force, or 'remove' it (free drops "
                                "only: a closed surface has none)"),
        "capillary_force": ("surface-energy", "surface tension: how the Laplace pressure acts: 'surface-energy' "
                            "(minus the gradient of gamma x the length of the surface polygon: pairwise, so on a closed "
                            "surface conservative with no resultant; its ends at walls and gaps: capillary_chain_ends), 'kernel-gradient' (the fitted p_l as "
                            "the opposite of the solver's pressure force of a uniform p_l: the near-surface layers in "
                            "equilibrium at p_l) or 'layer' (the fitted p_l as -p_l l n / m on the outermost layer: "
                            "CSF over one layer)"),
        "capillary_chain_ends": ("neutral", "surface tension, 'surface-energy' only: the ends of the surface polygon: "
                                 "'neutral' (an end next to a wall is pulled by its end edge: a neutral wall, contact "
                                 "angle 90 degrees; an end at a gap in the layer is not), 'pull' (every end: free "
                                 "liquid bodies only) or 'free' (none: the contact line spreads)"),
        "capillary_wall_normal": ("support", "surface tension, 'surface-energy' with 'neutral' ends: the wall normal at "
                                  "a contact line: 'support' (minus the kernel gradient summed over the wall particles "
                                  "within the support: normal to a lattice wall wherever the end sits) or 'near' (the "
                                  "kernel-weighted mean direction from the wall particles within 0.75 h_k, which tilts "
                                  "by up to ~13 degrees as the end slides: the sessile drop's contact angle crept "
                                  "-8.6 degrees with it, -0.5 with 'support')"),
        "curvature_smoothing": (1, "surface tension: passes of kernel averaging of the fitted curvature over the surface layer (0 = raw fit)"),
        "conduction_form": ("kirchhoff", "heat conduction sum: 'kirchhoff' (default), 'harmonic' (Cleary & Monaghan 1999) "
                            "or 'seed' (seed eq. 3 literally)"),
        "thermal_wall": ("mirror", "fixed-temperature wall particles: 'mirror' (2 T_w - T of the particle at "
                         "their mirror point) or 'constant' (T_w)"),
        "thermal_dt_factor": (0.1, "C of the explicit conduction limit dt <= C rho c h_k^2 / k (sub-steps if needed)"),
    }

    #: kept for experiments, not for results (measured; docs/surface_tension.md has the tables)
    experimental_options = {
        "surface_density=rho0": "hydrostatic tank at 20: the correction stops at its 500-iteration cap at t = 0.37 s "
                                "(54 particles beyond the 1 % tolerance); the default interior-mean gives a pressure "
                                "L2 of 0.45 %",
        "capillary_force=kernel-gradient": "water drop: mode-2 period +73 % at R0 = 10 d, a particle ejected at 20 d; "
                                           "74 degrees on a neutral wall; the slope at d = 0.25 mm blew up at 0.48 s",
        "capillary_force=layer": "drop at rest: pressure jump -10.3 % at R0 = 20 d; mode-2 period +20 % with a growing "
                                 "amplitude at 10 d; 44-48 degrees on a neutral wall",
        "capillary_chain_ends=free": "the sessile half-drop spreads to 54 degrees on a neutral wall",
        "capillary_wall_normal=near": "the former default: the sessile half-drop's contact angle creeps -8.6 degrees "
                                      "at 20 d (-1.9 with 'support')",
        "capillary_net_force=remove": "free liquid bodies only, and the default surface-energy force is pairwise (no "
                                      "net force on a closed surface): it removes nothing there; no case, test or "
                                      "variant uses it",
    }

    def resolved_options(self, scene: Scene) -> dict:
        given = dict(scene.backend_options)
        unknown = sorted(set(given) - set(self.options))
        if unknown:
            raise BackendOptionError(f"unknown option(s) {', '.join(unknown)} for backend '{self.name}'; "
                                     f"allowed: {', '.join(sorted(self.options))}")
        opts = {k: v[0] for k, v in self.options.items() if v[0] is not None}
        opts.update(resolve_variant(given))
        _check_choice(opts, "correction", ("one-sided", "two-sided"))
        _check_choice(opts, "surface_density", tuple(_SURFACE_MODES))
        _check_choice(opts, "time_integrator", ("auto", *_INTEGRATORS.values()))
        _check_choice(opts, "pressure_kernel_gradient", tuple(_GRAD_MODES))
        _check_choice(opts, "pressure_output", ("particle", "kernel-average"))
        _check_choice(opts, "capillary_net_force", ("keep", "remove"))
        _check_choice(opts, "capillary_force", tuple(_CAP_MODES))
        _check_choice(opts, "capillary_chain_ends", tuple(_CHAIN_ENDS))
        _check_choice(opts, "capillary_wall_normal", ("near", "support"))
        if "surface_tension" in scene.physics:
            walls = bool(np.any(scene.kind != FLUID)) or len(scene.walls) > 0
            if walls and opts["capillary_net_force"] == "remove":
                raise BackendOptionError("backend option capillary_net_force = 'remove' holds only for free liquid "
                                         "bodies (a closed surface); this scene has walls, where the net capillary "
                                         "force is the contact-line force: use 'keep'")
            if walls and opts["capillary_force"] == "surface-energy" and opts["capillary_chain_ends"] == "pull":
                raise BackendOptionError("backend option capillary_chain_ends = 'pull' holds only for free liquid "
                                         "bodies: it pulls the ends at gaps in the surface layer too, which opens them; "
                                         "use 'neutral' (ends at walls pulled, at gaps not) or 'free'")
        _check_choice(opts, "conduction_form", tuple(thermal.FORMS))
        _check_choice(opts, "thermal_wall", tuple(thermal.WALL_MODES))
        for key, lo, strict in (("artificial_viscosity", 0.0, False), ("correction_alpha", 0.0, True),
                                ("thermal_dt_factor", 0.0, True),
                                ("neighbour_skin", 0.0, True), ("wall_clearance", 0.0, False),
                                ("wall_contact", 0.0, False), ("particle_shifting", 0.0, False),
                                ("curvature_fit_radius", 0.0, True)):
            v = opts[key]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (v > lo if strict else v >= lo):
                raise BackendOptionError(f"backend option {key} must be a number {'>' if strict else '>='} {lo:g}, "
                                         f"got {v!r}")
        for key in ("min_correction_iterations", "max_correction_iterations", "curvature_smoothing"):
            v = opts[key]
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise BackendOptionError(f"backend option {key} must be a whole number >= 0, got {v!r}")
        for key in ("deficit_compensation", "wall_pressure_gravity", "compression_rate_limit"):
            if not isinstance(opts[key], bool):
                raise BackendOptionError(f"backend option {key} must be true or false, got {opts[key]!r}")
        return opts

    def compiled_parts(self, scene: Scene) -> frozenset[str]:
        """The step loop with or without the capillary force, the thermal model (or, for a
        scene that does not move, the static conduction solver alone)."""
        if "heat_conduction" in scene.physics and thermal.is_static(scene):
            return frozenset({"isph-numba:static-conduction"})
        loop = "isph-numba:loop-capillary" if "surface_tension" in scene.physics else "isph-numba:loop"
        return frozenset({loop} | ({"isph-numba:thermal"} if "heat_conduction" in scene.physics else set()))

    def resume_refusal(self, scene: Scene) -> str | None:
        """isph-numba continues a flow from positions, velocities and densities (its pressure,
        surface flags and curvature are recomputed from them every step); a
        thermal run also carries enthalpies and wall-heat sums that frames do not hold."""
        if "heat_conduction" in scene.physics:
            return (f"backend '{self.name}' cannot resume a run with heat conduction (the enthalpy and the "
                    f"wall-heat sums are not in the frames); run it again from t = 0")
        return None

    def run(self, scene: Scene, progress=None) -> RunOutput:
        check_supported(self, scene)
        opts = self.resolved_options(scene)
        num = scene.numerics
        d = scene.spacing
        hk = scene.hk
        dt = float(num["dt"])
        skin = float(opts["neighbour_skin"]) * d
        tol = float(num["density_tolerance"])
        thr = float(num.get("surface_threshold", 0.15)) * d
        ramp = float(num.get("gravity_ramp_time", 0.0))
        heat = "heat_conduction" in scene.physics
        if heat and thermal.is_static(scene):
            return thermal.run_static(scene, opts, hk, progress)
        clock = PhaseClock()

        # particle state, sorted by cell for memory locality; `order` maps back
        order = cell_order(np.ascontiguousarray(scene.position, dtype=np.float64), 2.0 * hk + skin)
        inv = np.empty_like(order)
        inv[order] = np.arange(len(order))
        kind = np.ascontiguousarray(scene.kind[order], dtype=np.int8)
        mat = scene.material[order]
        rho0 = np.array([scene.materials[m].density for m in mat], dtype=np.float64)
        nu = np.array([scene.materials[m].kinematic_viscosity for m in mat], dtype=np.float64)
        viscous = "viscosity" in scene.physics
        n = len(order)
        parts = Particles(
            pos=np.ascontiguousarray(scene.position[order], dtype=np.float64),
            vel=np.ascontiguousarray(scene.velocity[order], dtype=np.float64),
            mass=np.ascontiguousarray(scene.mass[order], dtype=np.float64),
            kind=kind, rho0=rho0, mu=rho0 * nu if viscous else np.zeros_like(rho0), rho=rho0.copy(),
            deficit=np.zeros(n), pressure=np.zeros(n), surf=np.zeros(n, dtype=np.int8))
        pos, vel, rho, pressure, surf = parts.pos, parts.vel, parts.rho, parts.pressure, parts.surf
        gx, gy = scene.gravity if "gravity" in scene.physics else (0.0, 0.0)
        alpha = float(opts["correction_alpha"])
        av_alpha = float(opts["artificial_viscosity"])
        av_c = alpha * hk / (math.sqrt(2.0) * dt)   # sound speed of one correction pass per step
        nu_art = av_alpha * av_c * hk / 8.0        # the artificial viscosity's kinematic viscosity [m2 s-1]
        nu_max = float(nu.max()) if viscous else 0.0
        stages = _explicit_stages(opts["time_integrator"], dt, hk, nu_max + nu_art,
                                  "surface_tension" in scene.physics)
        surface_on = "free_surface" in scene.physics
        settings = StepSettings(
            dt=dt, gx=float(gx), gy=float(gy), gravity_ramp=ramp, hk=hk, skin=skin,
            bounds=np.array(scene.bounds, dtype=np.float64), viscous=viscous, stages=stages,
            av_alpha=av_alpha, av_c=av_c, alpha=alpha, tol=tol,
            min_iterations=int(opts["min_correction_iterations"]),
            max_iterations=int(opts["max_correction_iterations"]),
            one_sided=opts["correction"] == "one-sided",
            # without the free_surface module nothing is detected: no surface density
            # substitution (surface_mode 2) and no is_surface output
            surface_mode=_SURFACE_MODES[opts["surface_density"]] if surface_on else 2,
            use_deficit=bool(opts["deficit_compensation"]), surface_threshold=thr,
            grad_mode=_GRAD_MODES[opts["pressure_kernel_gradient"]],
            wall_gravity=bool(opts["wall_pressure_gravity"]), rate_limit=bool(opts["compression_rate_limit"]),
            faces=np.array([[*w.start, *w.end, *w.normal] for w in scene.walls], dtype=np.float64).reshape(-1, 6),
            contact=float(opts["wall_contact"]) * d, shifting=float(opts["particle_shifting"]),
            clearance=float(opts["wall_clearance"]) * d, wall_depth=float(num.get("wall_layers", 4)) * d)
        cap = self._capillary(scene, opts, mat, n, thr, d)
        heat_model = thermal.Thermal(scene, order, pos, kind, parts.mass, rho, hk, opts) if heat else None
        # a thermal run searches pairs with conducting particles as fluid (see Thermal.pair_kind)
        nl = build_list(pos, kind, 2.0 * hk + skin, heat_model.pair_kind() if heat_model is not None else kind)
        if settings.use_deficit:
            rho_sum = rho0.copy()
            summation_density(pos, parts.mass, nl.fluid, nl.start, nl.index, hk, rho_sum)
            parts.deficit[:] = np.where(kind == FLUID, np.maximum(rho0 - rho_sum, 0.0), 0.0)

        out_steps = sorted({int(round(float(x) / dt)) for x in scene.output_times})
        log = step_log(out_steps[-1] + 1)
        k0 = 0                              # the first step (a resumed run starts later)
        if scene.resume is not None:
            refusal = self.resume_refusal(scene)
            if refusal:
                raise BackendOptionError(refusal)
            k0 = int(round(scene.resume.time / dt))
            if abs(k0 * dt - scene.resume.time) > 1e-6 * dt:
                raise BackendOptionError(f"cannot resume at t = {scene.resume.time:.9g} s: not a whole number of "
                                         f"steps of dt = {dt:g} s")
            # the deficit (above) is the initial lattice's; the flow goes on from the kept frame
            pos[:] = np.ascontiguousarray(scene.resume.position[order], dtype=np.float64)
            vel[:] = np.ascontiguousarray(scene.resume.velocity[order], dtype=np.float64)
            rho[:] = np.ascontiguousarray(scene.resume.density[order], dtype=np.float64)  # the rate limit reads it
            nl = build_list(pos, kind, 2.0 * hk + skin,
                            heat_model.pair_kind() if heat_model is not None else kind)
            out_steps = [s for s in out_steps if s > k0] or [k0]
        frame_vars = (("x", "y", "u", "v", "p", "rho") + (("is_surface",) if surface_on else ())
                      + (("curvature",) if cap.on else ()))
        frames: dict[str, list] = {k: [] for k in frame_vars}
        if heat_model is not None:
            frames.update(temperature=[], liquid_fraction=[])
        frame_times: list[float] = []
        wall_p = np.zeros(n)
        average_p = opts["pressure_output"] == "kernel-average"
        offset = np.zeros(n)
        ones = np.ones(n)

        def frame_fields(t, nl):
            """The frame's pressure (walls extrapolated, optionally kernel-averaged), surface
            flags and curvature at the current state (into wall_p, surf, cap.kappa)."""
            gf = stepper.gravity_factor(t, ramp)
            walls = all_rows(kind, WALL)       # every wall row: those with no fluid neighbour get 0
            wall_p[:] = pressure
            extrapolate_wall_pressure(pos, kind, pressure, rho, ones, walls, nl.start, nl.index, hk, gf * gx, gf * gy,
                                      wall_p)
            if average_p:
                smooth_p = wall_p.copy()
                shepard_average(pos, parts.mass, rho, wall_p, nl.fluid, nl.start, nl.index, hk, smooth_p)
                wall_p[:] = smooth_p
            if surface_on and settings.surface_mode == 2:   # flags not kept up to date by the step loop
                centroid_offset(pos, nl.fluid, nl.start, nl.index, hk, offset)
                flag_surface(offset, kind, thr, surf)
            if cap.on and cap.mode == MODE_SURFACE_ENERGY:   # the step loop needs no fit for this force
                fit_frame_curvature(pos, kind, nl, hk, cap)

        def take_frame(t, nl):
            frame_fields(t, nl)
            frame_times.append(t)
            frames["x"].append(pos[inv, 0].copy())
            frames["y"].append(pos[inv, 1].copy())
            frames["u"].append(vel[inv, 0].copy())
            frames["v"].append(vel[inv, 1].copy())
            frames["p"].append(wall_p[inv].copy())
            frames["rho"].append(rho[inv].copy())
            if surface_on:
                frames["is_surface"].append(surf[inv].astype(np.int8))
            if cap.on:
                frames["curvature"].append(cap.kappa[inv].copy())
            if heat_model is not None:
                for key, val in heat_model.frame(inv).items():
                    frames[key].append(val)

        step_loop = stepper.advance_capillary if cap.on else stepper.advance

        def advance(k, k_out, nl):
            return step_loop(parts, nl, settings, cap, log, k, k_out)

        # compile (or load from the cache) before the clock starts: no steps are taken
        with clock.phase("compilation"):
            advance(0, 0, nl)
            frame_fields(0.0, nl)
            if heat_model is not None:
                heat_model.compile(pos, kind, nl)
        k = k0
        rebuilds = 0
        wall0 = time.perf_counter()
        with clock.phase("output"):
            if out_steps[0] == 0 and k0 == 0:
                take_frame(0.0, nl)
                out_steps = out_steps[1:]
        status = stepper.STATUS_OK
        stop = None
        # "kinetic energy growing without a source", checked at each frame (from the t = 0 state)
        budget = EnergyBudget(np.asarray(scene.position, dtype=np.float64)[order],
                              np.asarray(scene.velocity, dtype=np.float64)[order], parts.mass, kind == FLUID,
                              (gx, gy), "surface_tension" in scene.physics)
        energy_broken = False
        for k_out in out_steps:
            if heat_model is None:
                status, k, nl, nr = advance(k, k_out, nl)
            else:   # one flow step, then one thermal step (seed Fig. 1)
                status, k, nl, nr = heat_model.advance_coupled(advance, k, k_out, nl, dt, pos, vel, kind, clock)
            rebuilds += nr
            t = k * dt
            with clock.phase("output"):
                take_frame(t, nl)
            if status != stepper.STATUS_OK:
                break
            if budget.broken(pos, vel):
                energy_broken = True
                break
            stop = stop_requested(progress, t, scene.end_time,
                                  f"{k} steps, {np.mean(log.iterations[k0:k]):.2f} corr. it/step")
            if stop is not None:
                break
        wall_time = time.perf_counter() - wall0
        clock.add_compiled(PHASES, log.phase_ns)
        out = self._output(frame_times, frames, log, k0, k)
        if heat_model is not None:
            out.diagnostics.update(heat_model.diagnostics(k))
            out.info.update(heat_model.info(dt))
        nfluid = int(np.count_nonzero(kind == FLUID))
        vmax_run = float(log.max_speed[k0:k].max()) if k > k0 else 0.0
        limits = _dt_limits(hk, nu_max, math.hypot(gx, gy), vmax_run, nu_art)
        if cap.on:
            limits["capillary"] = min(capillary_dt_limit(r, g_, hk)
                                      for r, g_ in set(zip(rho0.tolist(), cap.gamma.tolist())))
        binding = min(limits, key=limits.get)
        out.info.update({
            "steps": k - k0,
            "solver_wall_time_s": wall_time,
            "particle_steps_per_s": n * (k - k0) / wall_time if wall_time > 0 else float("nan"),
            "fluid_particle_steps_per_s": nfluid * (k - k0) / wall_time if wall_time > 0 else float("nan"),
            "mean_correction_iterations": float(np.mean(log.iterations[k0:k])) if k > k0 else 0.0,
            "max_correction_iterations": int(log.iterations[k0:k].max()) if k > k0 else 0,
            "neighbour_rebuilds": rebuilds,
            "wall_guard_moves_total": int(log.guard_moves[k0:k].sum()),
            "wall_contact_moves_total": int(log.contact_moves[k0:k].sum()),
            "wall_contact_moves_per_step_max": int(log.contact_moves[k0:k].max()) if k > k0 else 0,
            "kernel_scale_m": hk,
            "support_radius_m": 2 * hk,
            "explicit_integrator": _INTEGRATORS[stages],
            "viscous_number": dt * (nu_max + nu_art) / hk ** 2,
            "artificial_viscosity_m2_s": nu_art,
            "artificial_to_physical_viscosity": nu_art / nu_max if nu_max > 0 else float("inf") if nu_art > 0 else 0.0,
            "max_cfl_number": vmax_run * dt / hk,
            "binding_dt_criterion": binding,
            "dt_criteria_broken": ", ".join(f"{key} ({val:.3g} s)" for key, val in limits.items() if val < dt) or "none",
            **{f"dt_limit_{key}_s": val for key, val in limits.items()},
            **clock.info(wall_time),
            **{f"option_{key}": (val if not isinstance(val, bool) else int(val)) for key, val in opts.items()},
        })
        if status != stepper.STATUS_OK:
            criterion = _CRITERIA[status]
            # rho holds the constraint densities of the last correction pass (deficit included)
            count = offending_particles(criterion, pos, vel, kind == FLUID, scene.bounds, rho / parts.rho0 - 1.0, tol)
            raise SimulationBlowUp(
                f"{self.name}: {_STATUS_TEXT[status]} at t = {t:.6g} s (step {k}; "
                f"max density error {log.max_error[k - 1]:.3g}, tolerance {tol:g}, "
                f"{int(log.iterations[k - 1])} iterations"
                + (f"; {count} fluid particles" if count is not None else "") + ")",
                partial=out, time=t, criterion=criterion, step=k, particles=count)
        if energy_broken:
            raise budget.blow_up(self.name, pos, vel, t, k, out)
        if stop is not None:
            raise stop.with_partial(out)
        return out

    @staticmethod
    def _capillary(scene, opts, mat, n, thr, d) -> Capillary:
        """The surface-tension work space (idle when the case has no surface tension)."""
        on = "surface_tension" in scene.physics
        gamma = None
        if on:
            missing = sorted({scene.materials[m].name for m in set(mat.tolist())
                              if scene.materials[m].surface_tension is None})
            if missing:
                raise BackendOptionError(f"physics module surface_tension needs the surface tension of material(s) "
                                         f"{', '.join(missing)} (materials.toml key surface_tension)")
            gamma = np.array([scene.materials[m].surface_tension for m in mat], dtype=np.float64)
        return capillary_work(on, n, gamma, mode=_CAP_MODES[opts["capillary_force"]], threshold=thr,
                              fit_radius=float(opts["curvature_fit_radius"]) * d,
                              smoothing=int(opts["curvature_smoothing"]),
                              balance=opts["capillary_net_force"] == "remove",
                              chain_ends=_CHAIN_ENDS[opts["capillary_chain_ends"]],
                              support_normal=opts["capillary_wall_normal"] == "support")

    @staticmethod
    def _output(frame_times, frames, log, k0, k) -> RunOutput:
        return RunOutput(
            frame_times=np.array(frame_times),
            frames={key: np.array(val) for key, val in frames.items()},
            step_times=log.time[k0:k].copy(),
            diagnostics={
                "dt": log.dt[k0:k].copy(),
                "correction_iterations": log.iterations[k0:k].copy(),
                "max_density_error": log.max_error[k0:k].copy(),
                "kinetic_energy": log.kinetic_energy[k0:k].copy(),
                "max_speed": log.max_speed[k0:k].copy(),
                "wall_guard_moves": log.guard_moves[k0:k].copy(),
                "wall_contact_moves": log.contact_moves[k0:k].copy(),
                "wall_contact_impulse_x": log.contact_impulse_x[k0:k].copy(),
                "wall_contact_impulse_y": log.contact_impulse_y[k0:k].copy(),
                "particle_shift_max": log.shift_max[k0:k].copy(),
            },
        )


def _check_choice(opts, key, allowed):
    if opts[key] not in allowed:
        raise BackendOptionError(f"backend option {key} must be one of {', '.join(allowed)}; got {opts[key]!r}")


def _dt_limits(hk, nu_max, g, vmax, nu_art) -> dict[str, float]:
    """Stability bounds on dt [s] (the smallest binds): advective CFL 0.25 h_k/v_max
    (with the largest speed seen in the run), viscous 0.125 h_k^2/nu, force 0.25 sqrt(h_k/|g|)."""
    inf = float("inf")
    return {
        "cfl": 0.25 * hk / vmax if vmax > 0 else inf,
        "viscous": VISCOUS_EULER_LIMIT * hk * hk / (nu_max + nu_art) if (nu_max + nu_art) > 0 else inf,
        "force": 0.25 * math.sqrt(hk / g) if g > 0 else inf,
    }


_INTEGRATORS = {4: "jameson-rk4", 2: "jameson-rk2", 1: "euler"}


def _explicit_stages(choice: str, dt: float, hk: float, nu: float, tension: bool) -> int:
    """Stages of the explicit terms: 'jameson-rk4' (the seed's four), 'jameson-rk2' (the last
    two of the same scheme, a = 1/2, 1: second order), 'euler' (one), or 'auto'."""
    if choice != "auto":
        return {v: k for k, v in _INTEGRATORS.items()}[choice]
    if nu > 0.0 and dt > VISCOUS_EULER_LIMIT * hk * hk / nu:
        return 4           # only the four stages reach beyond Euler's viscous limit
    return 2 if tension else 1
