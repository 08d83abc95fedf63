"""Runs one sphbench scene in one of PySPH's schemes (``wcsph`` or ``sisph``).  Executed by
the PySPH environment's Python (``make pysph``), never imported by sphbench: it needs numpy and
PySPH only.

    python driver.py SCENE.npz OUTDIR

``SCENE.npz`` (written by ``backend.py``) holds the particles in the scene's order (position,
velocity, mass, kind: 0 fluid, 1 wall), the fluid's rho0 and nu, gravity, the spacing, the end
and output times and the scheme's settings (a JSON string, ``scheme`` among them).  PySPH dumps
a file at every output time into OUTDIR; the backend reads them back.  On stdout: ``PARTICLES
nf nw``, ``SETUP s`` (PySPH's code generation and compilation), ``PROGRESS t dt n`` now and
then (the time, the mean step over the last ``MEAN_OVER`` steps, the steps so far), ``SOLVE s`` (solver seconds, set-up and code generation
excluded) and ``STEPS n`` at the end.  OUTDIR/steps.bin (float64: the number of columns, then
a row per step, written as the step ends, so that a process that dies keeps them): (t, dt)
and, for SISPH, the pressure Poisson iterations of the step and -1 where the solve stopped at
its iteration limit (else 0).
A kill (SIGTERM) leaves the dumps written so far.
"""
import json
import os
import sys
import time

import numpy as np

OUT = sys.stdout
MEAN_OVER = 200          # steps in the PROGRESS line's mean dt


def say(*words):
    print(*words, file=OUT, flush=True)


def main(scene_path, outdir):
    from pysph.base.kernels import CubicSpline, QuinticSpline, WendlandQuintic
    from pysph.base.utils import get_particle_array
    from pysph.solver.application import Application
    from pysph.sph.integrator import PECIntegrator
    from pysph.sph.isph.sisph import SISPHScheme
    from pysph.sph.scheme import WCSPHScheme

    sc = np.load(scene_path)
    cfg = json.loads(str(sc["settings"]))
    sisph = cfg["scheme"] == "sisph"
    pos, vel, mass, kind = sc["position"], sc["velocity"], sc["mass"], sc["kind"]
    d = float(sc["spacing"])
    h = cfg["hdx"] * d
    rho0, nu = float(sc["rho0"]), float(sc["nu"])
    gx, gy = (float(v) for v in sc["gravity"])
    kernels = {"WendlandQuintic": WendlandQuintic, "CubicSpline": CubicSpline, "QuinticSpline": QuinticSpline}

    def array(name, rows):
        pa = get_particle_array(name=name, x=pos[rows, 0], y=pos[rows, 1], u=vel[rows, 0], v=vel[rows, 1],
                                m=mass[rows], rho=np.full(len(rows), rho0), h=np.full(len(rows), h))
        return pa

    fluid_rows, wall_rows = np.flatnonzero(kind == 0), np.flatnonzero(kind != 0)

    class Scene(Application):
        def create_scheme(self):
            if sisph:
                # the settings of PySPH's own dam-break example (free surface: internal_flow off)
                return SISPHScheme(["fluid"], ["wall"], dim=2, nu=nu, rho0=rho0, c0=cfg["c0"], alpha=cfg["alpha"],
                                   gx=gx, gy=gy, tolerance=cfg["tolerance"], max_iterations=cfg["max_iterations"],
                                   pref=rho0 * cfg["c0"] ** 2, internal_flow=False, hg_correction=True,
                                   gtvf=cfg["gtvf"], symmetric=True)
            return WCSPHScheme(["fluid"], ["wall"], dim=2, rho0=rho0, c0=cfg["c0"], h0=h, hdx=cfg["hdx"],
                               gamma=cfg["gamma"], gx=gx, gy=gy, alpha=cfg["alpha"], beta=cfg["beta"], nu=nu,
                               delta_sph=cfg["delta_sph"], delta=cfg["delta"])

        def configure_scheme(self):
            common = dict(kernel=kernels[cfg["kernel"]](dim=2), dt=cfg["dt"], tf=float(sc["end_time"]),
                          adaptive_timestep=True, pfreq=10 ** 9,
                          output_at_times=[float(t) for t in sc["output_times"]])
            if sisph:
                # a fixed dt, as in PySPH's example (its integrator is its own)
                self.scheme.configure_solver(**dict(common, adaptive_timestep=False))
            else:
                self.scheme.configure_solver(integrator_cls=PECIntegrator, n_damp=50, fixed_h=False, **common)

        def create_particles(self):
            arrays = [array("fluid", fluid_rows), array("wall", wall_rows)]
            self.scheme.setup_properties(arrays)       # (resets the arrays' properties: sid after it)
            for pa, rows in zip(arrays, (fluid_rows, wall_rows)):
                pa.add_property("sid", type="int", data=np.asarray(rows, dtype=np.int32))
                pa.add_output_arrays(["sid"])
            say("PARTICLES", len(fluid_rows), len(wall_rows))
            return arrays

        def post_step(self, solver):
            if sisph:     # PySPH's PPE solve keeps its iteration count on the fluid array
                n = float(solver.particles[0].iters[0])
                row = (solver.t, solver.dt, n, -1.0 if n >= cfg["max_iterations"] else 0.0)
            else:
                row = (solver.t, solver.dt)
            self._steps.write(np.array(row, dtype=np.float64).tobytes())   # unbuffered: kept if the process dies
            self._times.append(solver.t)
            if len(self._times) > MEAN_OVER + 1:
                del self._times[0]
            now = time.perf_counter()
            if now - self._shown > 2.0:
                self._shown = now
                n = len(self._times) - 1
                mean_dt = (self._times[-1] - self._times[0]) / n if n else float("nan")
                say("PROGRESS", solver.t, mean_dt, solver.count)

    app = Scene(fname="scene", output_dir=outdir)
    columns = 4 if sisph else 2
    os.makedirs(outdir, exist_ok=True)
    app._shown, app._times = 0.0, []
    app._steps = open(f"{outdir}/steps.bin", "ab", buffering=0)
    app._steps.write(np.array([columns], dtype=np.float64).tobytes())
    t0 = time.perf_counter()
    app.setup(["--quiet"] + (["--openmp"] if cfg["threads"] > 1 else []))   # code generation and compilation
    say("SETUP", time.perf_counter() - t0)
    t0 = time.perf_counter()
    app.solve()
    solve = time.perf_counter() - t0
    say("SOLVE", solve)
    say("STEPS", app.solver.count)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
