"""PySPH 1.0b2's schemes as sphbench backends: ``pysph-wcsph`` (weakly compressible) and
``pysph-sisph`` (incompressible, a projection method).

A solver nobody here wrote, run on the same case files: the proof that the backend contract
is not made to measure for our own solvers.  PySPH 1.0b2 does not install with current build
tools, so it lives in its own virtual environment (``make pysph``: ``.pysph/venv``, or the
Python named by ``SPHBENCH_PYSPH_PYTHON``), and this adapter runs it in a subprocess of that
environment (``driver.py``), exchanging the scene and the frames through files:

* the scene's particles become PySPH particle arrays, ``fluid`` and ``wall`` (the scene's wall
  particles as PySPH's boundary particles), with h = hdx d and PySPH's own defaults where the
  case says nothing: the settings of its own dam-break example (``examples/dam_break_2d.py``);
* ``pysph-wcsph``: the walls' density by continuity and pressure by the equation of state;
  ``hdx`` 1.3, the Wendland quintic kernel, the PEC integrator with its adaptive dt, Tait's
  equation with gamma = 7, c0 = 10 sqrt(2 g D) for a fluid of depth D, Monaghan's artificial
  viscosity alpha = 0.1; a run whose adaptive step collapses (the mean of its last 200 steps
  below 1 % of 0.125 h / c0, option ``dt_collapse``; healthy runs stay above 1.5 times it) is
  stopped as a ``dt-collapsed`` blow-up with its frames, not left to crawl (the impact at 40
  once held the matrix 25 minutes at dt = 1e-9 s);
* ``pysph-sisph`` (Muta, Ramachandran & Negi 2020, arXiv:1908.01762): a pressure Poisson
  equation by relaxed Jacobi to a relative tolerance of 0.05, p = 0 where rho / rho0 < 0.8
  (its free surface), the walls' pressure extrapolated from the fluid with the hydrostatic
  term, the generalised transport velocity, the quintic spline, hdx 1.3, a fixed
  dt = 0.125 h / sqrt(2 g D), and Monaghan's artificial viscosity alpha = 0.05 with
  c0 = 10 sqrt(2 g D) (an option; reported in the result as ``artificial_viscosity_m2_s``);
* the material's kinematic viscosity goes to the scheme's laminar viscosity (``viscosity``);
* PySPH dumps a file at every output time; the adapter reads them back in the scene's order
  (a particle property ``sid`` carries each particle's scene index).

Declared physics: gravity, viscosity, free_surface (neither scheme needs a detection
module: WCSPH's surface pressure falls to 0 with its density, SISPH's below its density
cutoff; no ``is_surface`` frames).  No surface tension, heat or solidification: PySPH has
them in other schemes, not mapped here.  A PySPH process that dies (a segfault, say) is a
blow-up with its exit signal and the time of its last dump ("external-crash"), keeping every
dumped frame.
"""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from ..interface import (FLUID, Backend, BackendError, BackendOptionError, RunOutput, Scene,
                         SimulationBlowUp, check_supported, resolve_options,
                         stop_requested)

DRIVER = Path(__file__).with_name("driver.py")
REPO = Path(__file__).resolve().parents[2]
BUILD = "make pysph"


def pysph_python() -> Path | None:
    """The PySPH environment's interpreter, if it exists."""
    given = os.environ.get("SPHBENCH_PYSPH_PYTHON")
    path = Path(given) if given else REPO / ".pysph" / "venv" / "bin" / "python"
    return path if path.is_file() and os.access(path, os.X_OK) else None


def pysph_version(python: Path) -> str | None:
    try:
        out = subprocess.run([str(python), "-c", "import pysph; print(pysph.__version__)"], capture_output=True,
                             text=True, timeout=60)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None if out.returncode == 0 else None


def _dumps(folder: Path) -> list[Path]:
    """PySPH's dump files in ``folder``, in the order it wrote them."""
    return sorted(folder.glob("scene_*.npz"), key=lambda p: int(p.stem.rsplit("_", 1)[-1])) \
        if folder.exists() else []


def _escaped(bounds, x, y, u, v):
    """(criterion, count) of fluid particles that are non-finite or outside ``bounds``, or None."""
    finite = np.isfinite(x) & np.isfinite(y) & np.isfinite(u) & np.isfinite(v)
    if not finite.all():
        return "non-finite", int((~finite).sum())
    xmin, xmax, ymin, ymax = bounds
    outside = (x < xmin) | (x > xmax) | (y < ymin) | (y > ymax)
    return ("left-domain", int(outside.sum())) if outside.any() else None


def _viscosity_info(alpha: float, h: float, c0: float, nu: float) -> dict:
    """Monaghan's artificial viscosity as a kinematic viscosity, alpha h c0 / 8, and its ratio to the physical one."""
    av = alpha * h * c0 / 8.0
    return {"artificial_viscosity_m2_s": av,
            "artificial_to_physical_viscosity": (av / nu) if nu > 0 else (float("inf") if av > 0 else 0.0)}


class _DumpWatch:
    """Looks at PySPH's newest complete dump (the one before the newest: the newest may be
    half written) at most every few seconds while it runs: True once a fluid particle in it
    is non-finite or outside the scene's bounds."""

    def __init__(self, scene: Scene, folder: Path, every: float = 5.0):
        self.bounds, self.folder, self.every = scene.bounds, folder, every
        self.seen: Path | None = None
        self.last = time.perf_counter()

    def broken(self) -> bool:
        now = time.perf_counter()
        if now - self.last < self.every:
            return False
        self.last = now
        files = _dumps(self.folder)
        if len(files) < 2 or files[-2] == self.seen:
            return False
        self.seen = files[-2]
        try:
            with np.load(self.seen, allow_pickle=True) as data:
                fluid = data["particles"].item()["fluid"]["arrays"]
        except Exception:  # noqa: BLE001 -- unreadable now: the frames are read again at the end
            return False
        return _escaped(self.bounds, *(np.asarray(fluid[k]) for k in ("x", "y", "u", "v"))) is not None


class PySPHBackend(Backend):
    """What PySPH's schemes share: the environment, the subprocess, the frames.  A scheme
    adds its options and its ``settings``."""
    scheme = ""
    supports = frozenset({"gravity", "viscosity", "free_surface"})
    follows_case_dt = False      # each scheme takes PySPH's own dt rule
    kernels = ("WendlandQuintic", "CubicSpline", "QuinticSpline")
    common_options = {
        "hdx": (1.3, "h / d (PySPH's default)"),
        "threads": (0, "OpenMP threads (0: the NUMBA_NUM_THREADS of the run, else every core)"),
    }
    numbers: tuple = (("hdx", 0.5, True),)       # (option, lower bound, strict) checked as numbers
    flags: tuple = ()                             # options checked as true / false

    def __init__(self):
        self._python = pysph_python()
        if self._python is None:
            raise BackendError(f"PySPH's environment is not built: run `{BUILD}` (it builds PySPH 1.0b2 into "
                               f".pysph/venv), or set SPHBENCH_PYSPH_PYTHON to a Python with PySPH")
        self.version = pysph_version(self._python) or "unknown"
        if self.version == "unknown":
            raise BackendError(f"{self._python} does not import pysph: rebuild it with `{BUILD}`")

    def resolved_options(self, scene: Scene) -> dict:
        opts = resolve_options(self, scene.backend_options)     # unknown names refused, defaults filled
        if opts["kernel"] not in self.kernels:
            raise BackendOptionError(f"backend option kernel must be one of {', '.join(map(repr, self.kernels))}, "
                                     f"got {opts['kernel']!r}")
        for key, lo, strict in self.numbers:
            v = opts[key]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or not (v > lo if strict else v >= lo):
                raise BackendOptionError(f"backend option {key} must be a number {'>' if strict else '>='} {lo:g}, "
                                         f"got {v!r}")
        for key in self.flags:
            if not isinstance(opts[key], bool):
                raise BackendOptionError(f"backend option {key} must be true or false, got {opts[key]!r}")
        if isinstance(opts["threads"], bool) or not isinstance(opts["threads"], int) or opts["threads"] < 0:
            raise BackendOptionError(f"backend option threads must be a whole number >= 0, got {opts['threads']!r}")
        fluids = {int(m) for m in scene.material[scene.kind == FLUID]}
        if len(fluids) > 1:
            raise BackendOptionError(f"backend '{self.name}' maps one fluid material; the scene has {len(fluids)}")
        return opts

    def settings(self, opts: dict, h: float, speed: float) -> dict:
        """The scheme's settings for the driver (``speed``: sqrt(2 |g| D), or the largest initial speed)."""
        raise NotImplementedError

    def scheme_info(self, opts: dict, settings: dict, nu: float) -> dict:
        """What the scheme adds to the result's info."""
        return {}

    def resume_refusal(self, scene: Scene) -> str | None:
        return f"backend '{self.name}' cannot resume a run (PySPH restarts from its own files, not mapped)"

    def run(self, scene: Scene, progress=None) -> RunOutput:
        check_supported(self, scene)
        opts = self.resolved_options(scene)
        fluid = scene.kind == FLUID
        mat = scene.materials[int(scene.material[fluid][0])]
        gx, gy = scene.gravity if "gravity" in scene.physics else (0.0, 0.0)
        g = math.hypot(gx, gy)
        along = scene.position[fluid] @ (np.array([gx, gy]) / g) if g > 0 else np.zeros(int(fluid.sum()))
        depth = float(along.max() - along.min()) if g > 0 else 0.0
        # the scale of the sound speed and dt: the free-fall speed over the depth or the largest
        # initial speed relative to the walls (to the fluid's mean velocity where there are none:
        # a patch carried along is the same flow, conformance's galilean_invariance)
        v = scene.velocity[fluid]
        rel = v - (0.0 if (~fluid).any() else v.mean(axis=0))
        speed = max(math.sqrt(2.0 * g * depth), float(np.hypot(rel[:, 0], rel[:, 1]).max()) if len(v) else 0.0,
                    1e-3)
        h = float(opts["hdx"]) * scene.spacing
        nu = mat.kinematic_viscosity if "viscosity" in scene.physics else 0.0
        threads = int(opts["threads"]) or int(os.environ.get("NUMBA_NUM_THREADS", os.cpu_count() or 1))
        settings = {"scheme": self.scheme, "hdx": float(opts["hdx"]), "kernel": opts["kernel"], "threads": threads,
                    "h": h, **self.settings(opts, h, speed)}
        with tempfile.TemporaryDirectory(prefix="sphbench-pysph-") as tmp:
            tmp = Path(tmp)
            np.savez(tmp / "scene.npz", position=scene.position, velocity=scene.velocity, mass=scene.mass,
                     kind=scene.kind, rho0=mat.density, nu=nu, gravity=np.array([gx, gy]), spacing=scene.spacing,
                     end_time=scene.end_time, output_times=np.asarray(scene.output_times),
                     settings=json.dumps(settings))
            env = dict(os.environ, OMP_NUM_THREADS=str(threads))
            t_start = time.perf_counter()
            proc = subprocess.Popen([str(self._python), str(DRIVER), str(tmp / "scene.npz"), str(tmp / "out")],
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                                    start_new_session=True)
            facts: dict = {}
            stop = collapsed = None
            escaped = False
            watch = _DumpWatch(scene, tmp / "out")
            log_tail: list[str] = []
            try:
                for line in proc.stdout:
                    word, _, rest = line.strip().partition(" ")
                    if word in ("PARTICLES", "SETUP", "SOLVE", "STEPS"):
                        facts[word] = rest
                        if word == "SETUP":
                            facts["solve_start"] = time.perf_counter()
                    elif word == "PROGRESS":
                        now_t, *dt_words = rest.split()
                        stop = stop_requested(progress, float(now_t), scene.end_time, "pysph")
                        if stop is not None:
                            os.killpg(proc.pid, signal.SIGTERM)
                            break
                        collapsed = _collapsed(settings, float(now_t), *dt_words)
                        if collapsed is not None:   # PySPH would go on with ever shorter steps: we stop it
                            os.killpg(proc.pid, signal.SIGTERM)
                            break
                        if watch.broken():   # PySPH does not stop a run whose particles fly off: we do
                            escaped = True
                            os.killpg(proc.pid, signal.SIGTERM)
                            break
                    else:
                        log_tail = (log_tail + [line.rstrip()])[-20:]
                proc.wait()
            except BaseException:
                if proc.poll() is None:
                    os.killpg(proc.pid, signal.SIGKILL)
                    proc.wait()
                raise
            err = proc.stderr.read() if proc.stderr else ""
            t_end = time.perf_counter()
            out = self._frames(scene, tmp / "out")
            total = time.perf_counter() - t_start
        setup = float(facts.get("SETUP", "nan"))
        solve = float(facts.get("SOLVE", "nan"))
        if not math.isfinite(solve):     # died or stopped: from the end of its set-up to its end
            solve = t_end - facts["solve_start"] if "solve_start" in facts else 0.0
        setup = setup if math.isfinite(setup) else max(total - solve, 0.0)
        steps = int(facts["STEPS"]) if facts.get("STEPS") else len(out.step_times)
        n, nf = scene.n_particles, scene.n_fluid
        wall = solve
        it = out.diagnostics.get("correction_iterations")
        if it is not None and len(it):
            out.info.update({"mean_correction_iterations": float(np.mean(it)),
                             "max_correction_iterations": int(np.max(it)),
                             "unconverged_pressure_solves": int(np.sum(out.diagnostics["correction_converged"] == 0))})
        out.info.update({
            "steps": steps,
            "solver_wall_time_s": wall,
            # PySPH generates and compiles its kernels in set-up: a phase of its own, never wall time
            "compile_time_s": setup,
            # the rest of the adapter's time: PySPH's process start and imports, the scene and dump files
            "pysph_exchange_s": max(total - setup - wall, 0.0),
            "particle_steps_per_s": n * steps / wall if wall > 0 and steps else float("nan"),
            "fluid_particle_steps_per_s": nf * steps / wall if wall > 0 and steps else float("nan"),
            "kernel_scale_m": h, "pysph_version": self.version, "openmp_threads": threads,
            **self.scheme_info(opts, settings, nu),
            **{f"option_{k}": (int(v) if isinstance(v, bool) else v) for k, v in opts.items()},
        })
        if stop is not None:
            raise stop.with_partial(out)
        bad = self._broken(scene, out)
        if bad is not None:
            # PySPH does not stop there: keep the frames up to the one that showed it, as any backend would
            criterion, t, count = bad
            keep = int(np.searchsorted(out.frame_times, t, side="right"))
            out.frame_times = out.frame_times[:keep]
            out.frames = {k: v[:keep] for k, v in out.frames.items()}
            steps = out.step_times <= t * (1 + 1e-12)
            out.step_times = out.step_times[steps]
            out.diagnostics = {k: v[steps] for k, v in out.diagnostics.items()}
            raise SimulationBlowUp(f"{self.name}: {count} fluid particles {criterion} at t = {t:.6g} s "
                                   f"(found in its frames{'; the PySPH process stopped there' if escaped else ''})",
                                   partial=out, time=t, criterion=criterion, particles=count)
        if collapsed is not None:
            t, mean_dt, floor = collapsed
            raise SimulationBlowUp(f"{self.name}: its time step collapsed: the mean of its last {MEAN_OVER} steps, "
                                   f"{mean_dt:.3g} s at t = {t:.6g} s, fell below the floor {floor:.3g} s "
                                   f"(dt_collapse x 0.125 h / c0); the PySPH process was stopped there",
                                   partial=out, time=t, criterion="dt-collapsed")
        if proc.returncode != 0:
            sig = -proc.returncode if proc.returncode < 0 else None
            last = float(out.frame_times[-1]) if len(out.frame_times) else 0.0
            why = (f"killed by signal {signal.Signals(sig).name}" if sig else f"exit status {proc.returncode}")
            detail = (err.strip().splitlines() or log_tail or [""])[-1][:300]
            raise SimulationBlowUp(f"{self.name}: the PySPH process died ({why}) after its dump at t = {last:.6g} s"
                                   + (f": {detail}" if detail else ""), partial=out, time=last,
                                   criterion="external-crash")
        return out

    def _frames(self, scene: Scene, folder: Path) -> RunOutput:
        """The dumps in ``folder`` as frames in the scene's particle order (the driver's
        ``sid``); PySPH writes them with numpy's savez (no h5py in its environment)."""
        names = ("x", "y", "u", "v", "p", "rho")
        times, frames = [], {k: [] for k in names}
        for path in _dumps(folder):
            try:
                with np.load(path, allow_pickle=True) as data:
                    solver = data["solver_data"].item()
                    arrays = data["particles"].item()
            except Exception:  # noqa: BLE001 -- a dump cut short by a kill: the frames before it stand
                break
            full = {k: np.zeros(scene.n_particles) for k in names}
            for pa in arrays.values():
                sid = np.asarray(pa["arrays"]["sid"], dtype=int)
                for k in names:
                    full[k][sid] = pa["arrays"][k]
            times.append(float(solver["t"]))
            for k in names:
                frames[k].append(full[k])
        n = scene.n_particles
        steps = np.zeros((0, 2))
        if (folder / "steps.bin").exists():       # a row per step, written as each step ends
            raw = np.fromfile(folder / "steps.bin", dtype=np.float64)
            if len(raw):
                columns = int(raw[0])
                rows = (len(raw) - 1) // columns
                steps = raw[1:1 + rows * columns].reshape(rows, columns)
        keep = np.ones(len(steps), dtype=bool)
        if len(steps):   # PySPH may call post_step twice at one time (a step shortened to an output time)
            keep = np.concatenate([[steps[0, 0] > 0.0], np.diff(steps[:, 0]) > 0.0])
        steps = steps[keep]
        t_end = steps[:, 0].copy()
        # the step's own dt from the times (after a step PySPH's solver.dt already holds the next one)
        diagnostics = {"dt": np.diff(np.concatenate([[0.0], t_end]))}
        if steps.shape[1] >= 4:   # the pressure solve's iterations and its figure (< 0: not converged)
            diagnostics["correction_iterations"] = steps[:, 2]
            diagnostics["correction_converged"] = (steps[:, 3] >= 0.0).astype(float)
        return RunOutput(frame_times=np.array(times),
                         frames={k: np.array(v) if v else np.zeros((0, n)) for k, v in frames.items()},
                         step_times=t_end, diagnostics=diagnostics)

    @staticmethod
    def _broken(scene: Scene, out: RunOutput):
        """The first frame with a non-finite or escaped fluid particle: (criterion, t, count)."""
        fluid = scene.kind == FLUID
        for k, t in enumerate(out.frame_times):
            bad = _escaped(scene.bounds, *(out.frames[q][k][fluid] for q in ("x", "y", "u", "v")))
            if bad is not None:
                return bad[0], float(t), bad[1]
        return None


MEAN_OVER = 200      # the driver's PROGRESS line: the mean dt over this many steps (driver.MEAN_OVER)
RAMP_STEPS = 50      # the PEC integrator's n_damp: the first steps are ramped up from a short one


def _collapsed(settings: dict, t: float, mean_dt: str = "nan", steps: str = "0"):
    """(t, mean dt, floor) where a PROGRESS line shows the adaptive step collapsed: the mean
    of its last MEAN_OVER steps below ``settings["dt_floor"]`` once the ramp is over; else None."""
    floor = float(settings.get("dt_floor", 0.0))
    mean = float(mean_dt)
    if floor > 0.0 and int(float(steps)) > RAMP_STEPS + MEAN_OVER and mean < floor:
        return t, mean, floor
    return None


class PySPHWCSPH(PySPHBackend):
    name = "pysph-wcsph"
    scheme = "wcsph"
    description = "PySPH 1.0b2's WCSPH scheme (Tait EOS, PEC, adaptive dt, Monaghan AV), run in its own environment"
    kernels = ("WendlandQuintic", "CubicSpline")
    options = {
        "hdx": PySPHBackend.common_options["hdx"],
        "kernel": ("WendlandQuintic", "PySPH kernel: 'WendlandQuintic' (its dam-break default) or 'CubicSpline'"),
        "alpha": (0.1, "Monaghan's artificial viscosity alpha (PySPH's default; 0 = off)"),
        "beta": (0.0, "Monaghan's artificial viscosity beta"),
        "gamma": (7.0, "Tait's exponent"),
        "sound_speed_factor": (10.0, "c0 = this x sqrt(2 |g| D), D the fluid's initial depth along g"),
        "delta_sph": (False, "PySPH's delta-SPH density diffusion (true/false)"),
        "delta": (0.1, "its coefficient"),
        "dt_collapse": (0.01, "stop the run as dt-collapsed when the mean of its last 200 adaptive steps falls "
                              "below this x 0.125 h / c0 (healthy runs stay above 1.5 x; 0 = never)"),
        "threads": PySPHBackend.common_options["threads"],
    }
    numbers = (("hdx", 0.5, True), ("alpha", 0.0, False), ("beta", 0.0, False), ("gamma", 1.0, False),
               ("sound_speed_factor", 1.0, True), ("delta", 0.0, False), ("dt_collapse", 0.0, False))
    flags = ("delta_sph",)

    def settings(self, opts, h, speed):
        c0 = float(opts["sound_speed_factor"]) * speed
        return {"alpha": float(opts["alpha"]), "beta": float(opts["beta"]), "gamma": float(opts["gamma"]),
                "c0": c0, "delta_sph": bool(opts["delta_sph"]), "delta": float(opts["delta"]),
                "dt": 0.125 * h / c0, "dt_floor": float(opts["dt_collapse"]) * 0.125 * h / c0}

    def scheme_info(self, opts, settings, nu):
        return {"sound_speed_m_s": settings["c0"],
                **_viscosity_info(float(opts["alpha"]), settings["h"], settings["c0"], nu)}


class PySPHSISPH(PySPHBackend):
    name = "pysph-sisph"
    scheme = "sisph"
    description = ("PySPH 1.0b2's simple iterative incompressible SPH (Muta, Ramachandran & Negi 2020: a "
                   "projection method, its pressure Poisson equation by relaxed Jacobi, p = 0 where "
                   "rho / rho0 < 0.8), run in its own environment")
    options = {
        "hdx": PySPHBackend.common_options["hdx"],
        "kernel": ("QuinticSpline", "PySPH kernel: 'QuinticSpline' (its SISPH default), 'WendlandQuintic' or "
                                    "'CubicSpline'"),
        "tolerance": (0.05, "the PPE solve stops when the mean change of p over the mean |p| is below this "
                            "(PySPH's default)"),
        "max_iterations": (1000, "the PPE solve's iteration limit (PySPH's default)"),
        "alpha": (0.05, "Monaghan's artificial viscosity alpha with c0 (PySPH's dam-break example; 0 = off)"),
        "sound_speed_factor": (10.0, "c0 = this x sqrt(2 |g| D) for the artificial viscosity and GTVF's "
                                     "background pressure rho0 c0^2 (no equation of state)"),
        "gtvf": (True, "the generalised transport velocity of Zhang, Hu & Adams 2017 (PySPH's example: on)"),
        "dt_factor": (0.125, "dt = this x h / sqrt(2 |g| D), fixed (PySPH's dam-break example)"),
        "threads": PySPHBackend.common_options["threads"],
    }
    numbers = (("hdx", 0.5, True), ("tolerance", 0.0, True), ("max_iterations", 1.0, False),
               ("alpha", 0.0, False), ("sound_speed_factor", 1.0, True), ("dt_factor", 0.0, True))
    flags = ("gtvf",)

    def resolved_options(self, scene):
        opts = super().resolved_options(scene)
        if opts["max_iterations"] != int(opts["max_iterations"]):
            raise BackendOptionError(f"backend option max_iterations must be a whole number >= 1, got "
                                     f"{opts['max_iterations']!r}")
        return opts

    def settings(self, opts, h, speed):
        return {"tolerance": float(opts["tolerance"]), "max_iterations": int(opts["max_iterations"]),
                "alpha": float(opts["alpha"]), "c0": float(opts["sound_speed_factor"]) * speed,
                "gtvf": bool(opts["gtvf"]), "dt": float(opts["dt_factor"]) * h / speed}

    def scheme_info(self, opts, settings, nu):
        return _viscosity_info(float(opts["alpha"]), settings["h"], settings["c0"], nu)
