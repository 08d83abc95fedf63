"""Heat conduction and solidification for ``isph-numba``: built and called only
when a case switches ``heat_conduction`` on, so an isothermal run never
touches this module.

State and update
    Each conducting particle (fluid, frozen or not) carries its specific
    enthalpy h; T and the liquid fraction f follow from it
    (:mod:`~sphbench.solvers.common.enthalpy`).  One thermal step is forward
    Euler on h:  h_a += dt q_a / m_a, with q_a the SPH conduction sum
    (:mod:`~sphbench.solvers.common.heat_conduction`).  Conductivity and
    specific heat of a particle are the mixture f k_l + (1 - f) k_s.

Time-step limit
    Explicit conduction is stable for dt <= C rho c h_k^2 / k (h_k the kernel
    scale, c the smallest specific heat of the particle's phases, k the
    largest conductivity; C = backend option ``thermal_dt_factor``, 0.1 by
    default).  A von Neumann analysis of the M4 pair sum on a square lattice
    at h_k = 2 d puts forward Euler's limit at C = 0.353 (Gershgorin: 0.197);
    0.1 leaves room for disordered particles and wall images.  (On the stefan
    case at n = 10 the front moves by < 0.1 % from C = 0.1 to 0.6 and goes
    wrong at 0.8: the modes near the limit are barely excited there.)  When the case's dt is larger, each step is split into the fewest
    equal thermal sub-steps that satisfy the limit; the run's info says so
    (``thermal_substeps``, ``dt_limit_thermal_s``).

Walls (``Scene.wall_thermal``: 1 fixed temperature, 0 insulated)
    Wall particles conduct through the same sum, with the conductivity of the
    particle they face.  Each wall particle has a mirror point: its reflection
    across the wall face it lies behind.  A *fixed* wall particle has the
    wall's temperature T_w (option ``thermal_wall = "constant"``) or, by
    default (``"mirror"``), the antisymmetric value 2 T_w - T_m of the
    conducting particle nearest its mirror point (within d/2), which makes a
    linear profile through the wall exact and puts T = T_w on the face
    itself.  An *insulated* wall particle takes T_m (a symmetric mirror:
    zero gradient through the face; on a lattice the pair fluxes cancel
    exactly).  A wall particle with no conducting particle at its mirror
    point (corner particles behind no face, or nothing there) falls back to
    T_w (fixed) or does not conduct (insulated).

Solidification
    A particle with f < 1/2 is rigid: in a moving scene it becomes a wall
    particle of the flow solver (velocity zero, pressure extrapolated, a
    no-slip neighbour) but stays a conducting particle here; it turns fluid
    again (at rest) if it melts back above f = 1/2.  Its mass never changes.
    ``latent_heat_density`` (a physics parameter) says how freezing's density
    change enters the heat budget: "solid" (default) gives a frozen particle
    the latent and sensible heat of ice at the solid density rho_s per unit
    of its (unchanged) volume, i.e. L and c_s scaled by rho_s / rho_0 per
    unit of its mass: the heat budget of the Neumann problem, whose latent
    term is rho_s L (the expansion flow is ignored there as here);
    "particle" keeps L and c_s per unit mass, i.e. the Neumann problem with
    rho_s = rho_0.

Energy bookkeeping
    Every step records the total enthalpy E = sum m_a h_a of the conducting
    particles and the heat that came in through fixed and insulated walls
    (the wall part of each q_a, summed).  With the harmonic form the pair
    terms between conducting particles cancel, so E - E(0) equals the wall
    heat to rounding; the seed's literal form does not conserve heat.

Static scenes
    A scene whose physics is only heat conduction and solidification and whose
    velocities are all zero cannot move: :func:`run_static` then advances the
    enthalpy alone, on one neighbour list built once, with no gravity, no
    pressure solve and no rebuild.  Pressure frames are zero (no gravity, no
    flow: the gauge pressure is exactly zero) and densities the rest density.
"""
from __future__ import annotations

import math
import time

import numpy as np
from numba import prange

from ..common.compiled import compiled
from ..common.enthalpy import enthalpies, pack_properties, update_state
from ..common.heat_conduction import FORM_KIRCHHOFF, FORMS, conduction_rate, kirchhoff
from ..common.neighbours import build_list, nearest_within, with_rows
from ..interface import FLUID, WALL, RunOutput, Scene, stop_requested

THERMAL_ONLY_PHYSICS = frozenset({"heat_conduction", "solidification"})
WALL_MODES = {"constant": 0, "mirror": 1}

#: Per-step diagnostics of a thermal run (units, meaning); see interface.STEP_DIAGNOSTICS.
DIAGNOSTICS = ("thermal_energy", "wall_heat_fixed", "wall_heat_insulated", "energy_imbalance", "thermal_substeps")


def is_static(scene: Scene) -> bool:
    """Nothing can move: only thermal physics and every particle at rest."""
    return scene.physics <= THERMAL_ONLY_PHYSICS and not np.any(scene.velocity)


def _face_mirrors(pos, kind, face):
    """Reflection of each wall particle across one face, for the particles behind
    it (negative signed distance, projection on the face); NaN elsewhere.
    Returns (mirror points, depth behind the face)."""
    x0, y0, x1, y1, nx, ny = face
    tx, ty = x1 - x0, y1 - y0
    s = ((pos[:, 0] - x0) * tx + (pos[:, 1] - y0) * ty) / (tx * tx + ty * ty)
    dist = (pos[:, 0] - x0) * nx + (pos[:, 1] - y0) * ny
    behind = (kind == WALL) & (dist < 0) & (s > 0) & (s < 1)
    out = np.full_like(pos, np.nan)
    out[behind, 0] = pos[behind, 0] - 2 * dist[behind] * nx
    out[behind, 1] = pos[behind, 1] - 2 * dist[behind] * ny
    return out, np.where(behind, -dist, np.inf)


def mirror_sources(pos, kind, conducting, faces, radius, static):
    """Each wall particle's mirror point and the particle whose temperature it mirrors.

    Static scenes: the nearest face whose mirror point holds a conducting particle
    (within ``radius``); failing that, the nearest face whose mirror point holds a
    wall particle that has such a source (a second-level source: wall corners
    between a fixed and an insulated wall).  Moving scenes: the nearest face
    (sources are looked up again every step).  Returns (mirror (N, 2), src (N,)
    with -1 for none, level (N,): 1 or 2 for rows whose source is a conducting or
    a wall particle)."""
    n = len(pos)
    mirror = np.full((n, 2), np.nan)
    src = -np.ones(n, np.int64)
    level = np.zeros(n, np.int8)
    cands = [_face_mirrors(pos, kind, f) for f in faces]
    best = np.full(n, np.inf)
    for m, depth in cands:
        take = depth < best
        if static:
            found = _nearest_sources(pos, conducting, m, radius)
            take &= found >= 0
            src[take] = found[take]
            level[take] = 1
        best[take] = depth[take]
        mirror[take] = m[take]
    if not static:
        return mirror, _nearest_sources(pos, conducting, mirror, radius), np.ones(n, np.int8)
    first = (level == 1).astype(np.uint8)
    best2 = np.full(n, np.inf)
    for m, depth in cands:
        found = _nearest_sources(pos, first, m, radius)
        take = (level != 1) & (found >= 0) & (depth < best2)
        src[take] = found[take]
        best2[take] = depth[take]
        mirror[take] = m[take]
    level[(level != 1) & (src >= 0)] = 2
    return mirror, src, level


def _nearest_sources(pos, conducting, mirror, radius):
    """For each row with a finite mirror point, the conducting particle nearest
    it within ``radius`` (-1 if none)."""
    return nearest_within(pos, conducting.astype(np.bool_), mirror, radius)


@compiled()
def _wall_temperatures(T, k, c, law, prow, kind, conducting, src, level, wall_fixed, wall_T, mode, active):
    """Temperatures of the wall rows from their mirror sources: first the rows whose
    source is a conducting particle, then those whose source is such a wall row.
    A wall row with a source is its image: it also takes the source's conductivity
    and specific heat (so that the pair terms of mirrored pairs cancel); one
    without takes those of each particle it faces (k, c = NaN)."""
    for lev in (1, 2):
        for j in range(T.shape[0]):
            if conducting[j] or kind[j] != WALL:
                continue
            s = src[j]
            if s >= 0 and level[j] != lev:
                continue
            if s < 0 and lev == 2:
                continue
            k[j] = k[s] if s >= 0 else np.nan
            c[j] = c[s] if s >= 0 else np.nan
            law[j] = law[s] if s >= 0 else -1
            prow[j] = prow[s] if s >= 0 else j
            if wall_fixed[j]:
                active[j] = 1
                T[j] = 2.0 * wall_T[j] - T[s] if (mode == 1 and s >= 0) else wall_T[j]
            elif s >= 0:
                active[j] = 1
                # a second-level source is a wall row: mirror its value back (a fixed
                # wall row's value is antisymmetric about T_w, an insulated one's not)
                T[j] = T[s]
            else:
                active[j] = 0


@compiled(parallel=True)
def _potentials(T, law, prow, k_s, k_l, props, phi):
    """Kirchhoff potential of every row with a temperature and a law (NaN otherwise);
    a wall image uses the law (property row ``prow``) of the particle it mirrors."""
    for i in prange(T.shape[0]):
        s = prow[i]
        if law[i] < 0 or not math.isfinite(T[i]):
            phi[i] = np.nan
            continue
        phi[i] = kirchhoff(T[i], k_s[s], k_l[s], props[s, 0], props[s, 1])


@compiled(parallel=True)
def _mixture(f, rows, k_s, k_l, props, k, c):
    for a in prange(rows.shape[0]):
        i = rows[a]
        k[i] = f[i] * k_l[i] + (1.0 - f[i]) * k_s[i]
        c[i] = f[i] * props[i, 3] + (1.0 - f[i]) * props[i, 2]


@compiled(parallel=True)
def _add_heat(h, q, qf, qn, mass, dt, rows):
    """h += dt q / m on the conducting rows; returns the wall heats of the step (fixed, insulated)."""
    sf = 0.0
    sn = 0.0
    for a in prange(rows.shape[0]):
        i = rows[a]
        h[i] += dt * q[i] / mass[i]
        sf += qf[i]
        sn += qn[i]
    return dt * sf, dt * sn


@compiled(parallel=True)
def _energy(h, mass, rows):
    e = 0.0
    for a in prange(rows.shape[0]):
        i = rows[a]
        e += mass[i] * h[i]
    return e


@compiled()
def advance_enthalpy(n_steps, dt, pos, mass, rho, kind, conducting, src, level, wall_fixed, wall_T, mode, active,
                     props, k_s, k_l, law, prow, phi, h, T, f, k, c, rows, start, index, hk, form, q, qf, qn, acc):
    """``n_steps`` forward-Euler steps of h on the conducting ``rows``; ``acc`` = [E, Q_fixed,
    Q_insulated] (E recomputed at the end, Q accumulated)."""
    for _ in range(n_steps):
        _mixture(f, rows, k_s, k_l, props, k, c)
        _wall_temperatures(T, k, c, law, prow, kind, conducting, src, level, wall_fixed, wall_T, mode, active)
        if form == FORM_KIRCHHOFF:
            _potentials(T, law, prow, k_s, k_l, props, phi)
        conduction_rate(pos, mass, rho, k, c, T, conducting, active, wall_fixed, rows, start, index, hk, form,
                        law, phi, k_s, k_l, props, q, qf, qn)
        df, dn = _add_heat(h, q, qf, qn, mass, dt, rows)
        acc[1] += df
        acc[2] += dn
        update_state(h, props, conducting, T, f)
    acc[0] = _energy(h, mass, rows)


class Thermal:
    """Thermal state of a run, in the backend's (sorted) particle order."""

    def __init__(self, scene: Scene, order: np.ndarray, pos: np.ndarray, kind: np.ndarray, mass: np.ndarray,
                 rho: np.ndarray, hk: float, opts: dict):
        n = len(order)
        mats = [scene.materials[m] for m in scene.material[order]]
        solid = "solidification" in scene.physics
        num = scene.numerics
        self.form = FORMS[opts["conduction_form"]]
        self.mode = WALL_MODES[opts["thermal_wall"]]
        self.hk = hk
        self.mass, self.rho = mass, rho
        self.conducting = (kind == FLUID).astype(np.uint8)
        self.wall_fixed = np.asarray(scene.wall_thermal, dtype=np.uint8)[order]
        T0 = np.asarray(scene.temperature, dtype=np.float64)[order]
        self.wall_T = np.where(kind == WALL, T0, np.nan)
        k_l = np.array([m.conductivity for m in mats], dtype=np.float64)
        c_l = np.array([m.specific_heat for m in mats], dtype=np.float64)
        if solid:
            basis = num.get("latent_heat_density", "solid")
            scale = np.array([(m.solid_density / m.density) if basis == "solid" else 1.0 for m in mats])
            k_s = np.array([m.solid_conductivity for m in mats], dtype=np.float64)
            c_s = np.array([m.solid_specific_heat for m in mats], dtype=np.float64) * scale
            L = np.array([m.latent_heat for m in mats], dtype=np.float64) * scale
            T_m = np.array([m.freezing_point for m in mats], dtype=np.float64)
            dT = float(num.get("mushy_interval", 0.0))
        else:   # no phase change: one phase with the liquid's properties, h = c T (T in K > 0)
            k_s, c_s, L, dT = k_l.copy(), c_l.copy(), np.zeros(n), 0.0
            T_m = np.zeros(n)
        self.k_s, self.k_l = k_s, k_l
        self.props = pack_properties(T_m, dT, c_s, c_l, L)
        self.T = np.where(kind == FLUID, T0, np.nan)
        self.h = np.where(kind == FLUID, enthalpies(np.nan_to_num(self.T), self.props), 0.0)
        self.f = np.ones(n)
        update_state(self.h, self.props, self.conducting, self.T, self.f)
        self.k = np.zeros(n)
        self.c = np.zeros(n)
        self.q, self.qf, self.qn = np.zeros(n), np.zeros(n), np.zeros(n)
        self.active = np.zeros(n, np.uint8)
        self.law = np.asarray(scene.material[order], dtype=np.int64).copy()
        self.prow = np.arange(n, dtype=np.int64)
        self.phi = np.zeros(n)
        faces = np.array([[*w.start, *w.end, *w.normal] for w in scene.walls], dtype=np.float64).reshape(-1, 6)
        self.d = scene.spacing
        self.mirror, self.src, self.level = mirror_sources(pos, kind, self.conducting, faces, 0.5 * self.d,
                                                           static=is_static(scene))
        self.acc = np.zeros(3)
        self.acc[0] = float(np.sum(mass * self.h * self.conducting))
        self.E0 = self.acc[0]
        cond = self.conducting.astype(bool)
        c_min = np.minimum(c_s, c_l)[cond]
        k_max = np.maximum(k_s, k_l)[cond]
        self.dt_limit = float(opts["thermal_dt_factor"]) * hk * hk * float(np.min(rho[cond] * c_min / k_max))
        self.series = {name: [] for name in DIAGNOSTICS}
        self.rows = np.flatnonzero(self.conducting).astype(np.int32)     # the conducting rows

    def substeps(self, dt: float) -> int:
        return max(1, math.ceil(dt / self.dt_limit * (1 - 1e-12)))

    def thermal_list(self, pos, skin=0.0):
        """A neighbour list for conduction alone (static scenes; radius 2 h_k + ``skin``):
        conducting rows list every neighbour, walls only conducting ones."""
        tk = self.pair_kind()
        return build_list(pos, tk, 2.0 * self.hk + skin, tk)

    def pair_kind(self):
        """The kinds to search pairs with: conducting particles (fluid or frozen, rigid or
        not) as fluid, so that the moving flow's list (``common.neighbours.build_list``)
        also holds the conduction's pairs (frozen-frozen, frozen-wall)."""
        return np.where(self.conducting.astype(bool), FLUID, WALL).astype(np.int8)

    def step(self, dt, pos, kind, nl, moving=False):
        """Advance h over dt (in sub-steps if the limit needs it) and record diagnostics."""
        n_sub = self.substeps(dt)
        if moving:
            # wall rows do not move, so their mirror points stay; the particles at them change
            self.src = _nearest_sources(pos, self.conducting, self.mirror, 0.5 * self.d)
        self._advance(n_sub, dt / n_sub, pos, kind, nl)
        self.record(n_sub)

    def _advance(self, n_sub, dt, pos, kind, nl):
        advance_enthalpy(n_sub, dt, pos, self.mass, self.rho, kind, self.conducting, self.src, self.level,
                         self.wall_fixed, self.wall_T, self.mode, self.active, self.props, self.k_s, self.k_l,
                         self.law, self.prow, self.phi, self.h, self.T, self.f, self.k, self.c, self.rows, nl.start,
                         nl.index, self.hk, self.form, self.q, self.qf, self.qn, self.acc)

    def compile(self, pos, kind, nl):
        """Compile (or load from the cache) the thermal step without taking one."""
        _nearest_sources(pos, self.conducting, self.mirror, 0.5 * self.d)
        e = self.acc[0]
        self._advance(0, 0.0, pos, kind, nl)
        self.acc[0] = e

    def record(self, n_sub):
        E, qf, qn = self.acc
        q = qf + qn
        dE = E - self.E0
        scale = max(abs(q), abs(dE))
        self.series["thermal_energy"].append(E)
        self.series["wall_heat_fixed"].append(qf)
        self.series["wall_heat_insulated"].append(qn)
        self.series["energy_imbalance"].append(abs(dE - q) / scale if scale > 0 else 0.0)
        self.series["thermal_substeps"].append(n_sub)

    def diagnostics(self, n_steps: int | None = None) -> dict[str, np.ndarray]:
        """The per-step series, NaN-padded to ``n_steps`` (a flow step that failed has no thermal step)."""
        out = {}
        for name, v in self.series.items():
            a = np.asarray(v, dtype=np.float64)
            if n_steps is not None and len(a) < n_steps:
                a = np.concatenate([a, np.full(n_steps - len(a), np.nan)])
            out[name] = a[:n_steps] if n_steps is not None else a
        return out

    def advance_coupled(self, advance, k, k_out, nl, dt, pos, vel, kind, clock):
        """Moving scenes: flow steps from ``k`` to ``k_out`` through ``advance(k, k + 1, nl)``
        (the backend's compiled step loop), each followed by a thermal step on the flow's
        own neighbour list (searched with :meth:`pair_kind`, so it holds the conduction's
        pairs) and by the rigid-particle update, after which the list takes the new rows
        (its pairs were searched with kinds that do not change).  Thermal work is timed as
        the ``thermal`` phase of ``clock``."""
        status = 0
        rebuilds = 0
        while k < k_out:
            status, k, nl, nr = advance(k, k + 1, nl)
            rebuilds += nr
            if status != 0:
                break
            with clock.phase("thermal"):
                self.step(dt, pos, kind, nl, moving=True)
                if any(self.update_rigid(kind, vel)):
                    nl = with_rows(nl, kind)
        return status, k, nl, rebuilds

    def frame(self, inv) -> dict[str, np.ndarray]:
        cond = self.conducting.astype(bool)
        T = np.where(cond, self.T, self.wall_T)
        f = np.where(cond, self.f, np.nan)
        return {"temperature": T[inv].copy(), "liquid_fraction": f[inv].copy()}

    def info(self, dt) -> dict:
        return {"dt_limit_thermal_s": self.dt_limit, "thermal_substeps": self.substeps(dt),
                "thermal_dt_criterion": "dt <= thermal_dt_factor * rho c_min h_k^2 / k_max",
                "conduction_form": [k for k, v in FORMS.items() if v == self.form][0],
                "thermal_wall": [k for k, v in WALL_MODES.items() if v == self.mode][0],
                "wall_particles_without_mirror": int(np.sum((self.src < 0) & (self.conducting == 0)
                                                            & ~np.isnan(self.wall_T)))}

    def update_rigid(self, kind, vel) -> tuple[int, int]:
        """Frozen (f < 1/2) conducting particles become rigid walls of the flow, melted
        ones fluid again at rest; returns how many froze and how many melted."""
        cond = self.conducting.astype(bool)
        frozen = cond & (self.f < 0.5)
        to_wall = frozen & (kind == FLUID)
        to_fluid = cond & ~frozen & (kind == WALL)
        n_wall, n_fluid = int(to_wall.sum()), int(to_fluid.sum())
        if n_wall or n_fluid:
            kind[to_wall] = WALL
            kind[to_fluid] = FLUID
            vel[to_wall | to_fluid] = 0.0
        return n_wall, n_fluid


def run_static(scene: Scene, opts: dict, hk: float, progress=None) -> RunOutput:
    """Thermal-only run of a scene in which nothing moves (see the module doc)."""
    from ..common.neighbours import cell_order

    dt = float(scene.numerics["dt"])
    order = cell_order(np.ascontiguousarray(scene.position, dtype=np.float64), 2.0 * hk)
    pos = np.ascontiguousarray(scene.position[order], dtype=np.float64)
    kind = np.ascontiguousarray(scene.kind[order], dtype=np.int8)
    mass = np.ascontiguousarray(scene.mass[order], dtype=np.float64)
    rho = np.array([scene.materials[m].density for m in scene.material[order]], dtype=np.float64)
    inv = np.empty_like(order)
    inv[order] = np.arange(len(order))
    th = Thermal(scene, order, pos, kind, mass, rho, hk, opts)
    nl = th.thermal_list(pos)
    out_steps = sorted({int(round(float(x) / dt)) for x in scene.output_times})
    frames = {k: [] for k in ("x", "y", "u", "v", "p", "rho", "temperature", "liquid_fraction")}
    zeros = np.zeros(len(pos))
    frame_times = []

    def take_frame(t):
        frame_times.append(t)
        frames["x"].append(pos[inv, 0].copy())
        frames["y"].append(pos[inv, 1].copy())
        for key in ("u", "v", "p"):
            frames[key].append(zeros.copy())
        frames["rho"].append(rho[inv].copy())
        for key, val in th.frame(inv).items():
            frames[key].append(val)

    n_sub = th.substeps(dt)
    k = 0
    t0 = time.perf_counter()
    th.compile(pos, kind, nl)            # compile (or load) before the clock starts
    compile_time = time.perf_counter() - t0
    wall0 = time.perf_counter()
    if out_steps[0] == 0:
        take_frame(0.0)
        out_steps = out_steps[1:]
    stop = None
    for k_out in out_steps:
        # one compiled call per step, so that the diagnostics have one entry a step
        while k < k_out:
            th._advance(n_sub, dt / n_sub, pos, kind, nl)
            th.record(n_sub)
            k += 1
        take_frame(k * dt)
        stop = stop_requested(progress, k * dt, scene.end_time, f"{k} steps (thermal only, {n_sub} sub-steps each)")
        if stop is not None:
            break
    wall_time = time.perf_counter() - wall0
    n = len(pos)
    diag = th.diagnostics()
    diag["dt"] = np.full(k, dt)
    info = {"steps": k, "solver_wall_time_s": wall_time, "thermal_only_path": 1, "mean_correction_iterations": 0.0,
            "particle_steps_per_s": n * k / wall_time if wall_time > 0 else float("nan"),
            "neighbour_rebuilds": 0, "kernel_scale_m": hk, "support_radius_m": 2 * hk,
            "binding_dt_criterion": "thermal", "compile_time_s": compile_time, **th.info(dt),
            **{f"option_{key}": (val if not isinstance(val, bool) else int(val)) for key, val in opts.items()}}
    out = RunOutput(frame_times=np.array(frame_times), frames={key: np.array(v) for key, v in frames.items()},
                    step_times=(np.arange(k) + 1) * dt, diagnostics=diag, info=info)
    if stop is not None:
        raise stop.with_partial(out)
    return out
