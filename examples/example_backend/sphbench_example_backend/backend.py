"""``example-wcsph``: the smallest honest weakly compressible SPH backend.

It is assembled in plain Python from the compiled pieces sphbench exports in
``sphbench.solvers.common`` (neighbour list, Tait equation of state, Adami
walls, pressure gradient, Morris viscosity, continuity equation, free-surface
detection, gravity ramp), and integrates with symplectic Euler at a fixed
step: per step

    v <- v + dt a(r, v, rho),   rho <- rho + dt D(r, v),   r <- r + dt v.

No density diffusion, no adaptive step: it is first order and noisier than
``wcsph-numba``, and that is the point of the example; it shows what a backend
must provide, not how to make a good one.
"""
from __future__ import annotations

import math

import numpy as np

from sphbench.solvers.common.continuity import continuity_rate
from sphbench.solvers.common.equation_of_state import TAIT_GAMMA, free_fall_speed, tait_density, tait_pressure
from sphbench.solvers.common.free_surface import centroid_offset, flag_surface
from sphbench.solvers.common.gravity import gravity_factor
from sphbench.solvers.common.kernels import kernel_scale
from sphbench.solvers.common.neighbours import build_list
from sphbench.solvers.common.pressure_gradient import pressure_acceleration
from sphbench.solvers.common.viscosity import viscous_acceleration
from sphbench.solvers.common.walls import extrapolate_wall_pressure
from sphbench.solvers.interface import (FLUID, BackendOptionError, RunOutput, SimulationBlowUp,
                                        check_supported, resolve_options)


class ExampleWCSPH:
    name = "example-wcsph"
    version = "0.1.0"
    description = "Worked example: explicit WCSPH from sphbench.solvers.common, symplectic Euler, fixed dt"
    supports = frozenset({"gravity", "viscosity", "free_surface"})
    options = {"sound_speed_factor": (10.0, "c0 = factor x max(sqrt(2 g H), initial speed)")}

    def run(self, scene, progress=None) -> RunOutput:
        check_supported(self, scene)                      # refuse what we do not implement
        opts = resolve_options(self, scene.backend_options)
        fluid = scene.kind == FLUID
        n = scene.n_particles
        hk = kernel_scale(scene.numerics["h_factor"] * scene.spacing, scene.numerics["kernel_support"])
        g = np.array(scene.gravity if "gravity" in scene.physics else (0.0, 0.0))
        height = np.ptp(scene.position[fluid, 1]) + scene.spacing
        v_rel = scene.velocity[fluid] - scene.velocity[fluid].mean(axis=0)
        u = max(free_fall_speed(float(np.hypot(*g)), height), float(np.abs(v_rel).max(initial=0.0)) * math.sqrt(2))
        if u <= 0.0:
            raise BackendOptionError(f"{self.name}: case '{scene.case}' gives no speed scale (no gravity, no motion)")
        c0 = float(opts["sound_speed_factor"]) * u
        nu = max(m.kinematic_viscosity for m in scene.materials) if "viscosity" in scene.physics else 0.0
        dt_max = min(float(scene.numerics["dt"]), 0.2 * hk / c0, 0.125 * hk * hk / nu if nu > 0 else math.inf)

        pos = scene.position.astype(float)                # copies: the scene is not modified
        vel = np.where(fluid[:, None], scene.velocity, 0.0)
        mass = scene.mass.astype(float)
        kind = scene.kind
        rho0 = np.array([scene.materials[k].density for k in scene.material])
        mu = rho0 * np.array([scene.materials[k].kinematic_viscosity for k in scene.material])
        b = rho0 * c0 ** 2 / TAIT_GAMMA
        rho, p, ones = rho0.copy(), np.zeros(n), np.ones(n)
        acc, acc_visc, drho = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros(n)
        offset, surface = np.zeros(n), np.zeros(n, dtype=np.int8)
        names = ["x", "y", "u", "v", "p", "rho"] + (["is_surface"] if "free_surface" in scene.physics else [])
        frames = {k: [] for k in names}
        frame_times, step_times, dts = [], [], []
        xmin, xmax, ymin, ymax = scene.bounds

        def take_frame(t, nl):
            frame_times.append(t)
            for key, arr in (("x", pos[:, 0]), ("y", pos[:, 1]), ("u", vel[:, 0]), ("v", vel[:, 1]),
                             ("p", p), ("rho", rho)):
                frames[key].append(arr.copy())
            if "is_surface" in frames:
                centroid_offset(pos, nl.fluid, nl.start, nl.index, hk, offset)
                flag_surface(offset, kind, 0.15 * scene.spacing, surface)
                frames["is_surface"].append(surface.copy())

        def output(info=None):
            return RunOutput(frame_times=np.array(frame_times), frames={k: np.array(v) for k, v in frames.items()},
                             step_times=np.array(step_times), diagnostics={"dt": np.array(dts)},
                             info={"steps": len(dts), "sound_speed_m_s": c0, **(info or {})})

        t = 0.0
        nl = build_list(pos, kind, 2.0 * hk)     # the pairs, the fluid rows and the wall rows
        take_frame(0.0, nl)
        for t_out in scene.output_times[1:]:
            steps = max(1, math.ceil((t_out - t) / dt_max - 1e-9))   # whole steps onto the output time
            dt = (t_out - t) / steps
            for _ in range(steps):
                nl = build_list(pos, kind, 2.0 * hk)
                fl, wl, start, index = nl.fluid, nl.walls, nl.start, nl.index
                gf = gravity_factor(t, float(scene.numerics.get("gravity_ramp_time", 0.0)))
                tait_pressure(rho, rho0, b, fl, TAIT_GAMMA, p)
                extrapolate_wall_pressure(pos, kind, p, rho, ones, wl, start, index, hk, gf * g[0], gf * g[1], p)
                tait_density(p, rho0, b, wl, TAIT_GAMMA, rho)
                pressure_acceleration(pos, mass, p / rho ** 2, fl, start, index, hk, 1, acc)
                if nu > 0:
                    viscous_acceleration(pos, vel, mass, rho, mu, kind, fl, start, index, hk, 0.0, 0.0, acc_visc)
                    acc += acc_visc
                vel[fluid] += dt * (acc[fluid] + gf * g)
                continuity_rate(pos, vel, mass, kind, fl, start, index, hk, drho)
                rho[fluid] += dt * drho[fluid]
                pos[fluid] += dt * vel[fluid]
                t += dt
                step_times.append(t)
                dts.append(dt)
                x, y = pos[fluid, 0], pos[fluid, 1]
                if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(vel))):
                    raise SimulationBlowUp(f"{self.name}: non-finite values at t = {t:.6g} s", partial=output(), time=t)
                if np.any((x < xmin) | (x > xmax) | (y < ymin) | (y > ymax)):
                    raise SimulationBlowUp(f"{self.name}: a fluid particle left the domain at t = {t:.6g} s",
                                           partial=output(), time=t)
            t = float(t_out)                                  # land exactly (the sum of steps may round)
            take_frame(t, nl)
            if progress is not None:
                progress(t, scene.end_time, f"{len(dts)} steps")
        return output()
