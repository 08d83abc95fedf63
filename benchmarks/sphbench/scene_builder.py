"""From a resolved run (:class:`~sphbench.cases.RunSpec`) to a backend
:class:`~sphbench.solvers.interface.Scene`: particles on lattices.

* Fluid blocks: particles at the centres of a square lattice of spacing d
  filling the block, (i + 1/2) d from its lower-left corner (``shape =
  "ellipse"``: only the lattice points inside the inscribed ellipse;
  ``"half-ellipse"``: inside the upper half-ellipse standing on the block's
  bottom edge).
* Inclined plates: the scene is built in the plate's frame (the floor is
  y = 0) and gravity is tilted, g (sin a, -cos a), a = ``gravity_angle_deg``.
* Tanks (open at the top) and wall blocks: the same lattice continued into the
  walls, ``wall_layers`` layers thick; "auto" = ceil(support radius / d),
  the fewest layers that give a fluid particle touching the wall a full kernel.
* Masses: m = rho0 d^2 / sum_b d^2 W_ab(lattice), so that an unperturbed
  interior particle's summation density is exactly rho0 (the lattice sum of
  the M4 kernel differs from 1 by a fraction of a per cent).  Wall particles
  take the density and mass of the (first) fluid.
* Thermal cases: ``Scene.temperature`` holds each fluid block's initial
  temperature and each fixed wall's temperature (NaN on insulated walls);
  ``Scene.wall_thermal`` is 1 on fixed-temperature wall particles, 0 elsewhere.
"""
from __future__ import annotations

import math

import numpy as np

from sphbench.solvers.common.kernels import kernel_scale, lattice_kernel_sum
from sphbench.solvers.interface import FLUID, WALL, Scene, Wall

from . import materials
from .cases import CaseError, RunSpec


def _lattice(origin, size, d):
    nx = max(int(round(size[0] / d)), 1)
    ny = max(int(round(size[1] / d)), 1)
    gx, gy = np.meshgrid(origin[0] + (np.arange(nx) + 0.5) * d, origin[1] + (np.arange(ny) + 0.5) * d)
    return np.column_stack([gx.ravel(), gy.ravel()])


def _ellipse(origin, size, d):
    """The lattice points of the block that lie inside its inscribed ellipse."""
    pts = _lattice(origin, size, d)
    a, b = 0.5 * size[0], 0.5 * size[1]
    cx, cy = origin[0] + a, origin[1] + b
    inside = ((pts[:, 0] - cx) / a) ** 2 + ((pts[:, 1] - cy) / b) ** 2 <= 1.0
    return pts[inside]


def _half_ellipse(origin, size, d):
    """The lattice points of the block inside the upper half of the ellipse of semi-axes
    (width / 2, height) centred on the middle of the block's bottom edge."""
    pts = _lattice(origin, size, d)
    a, b = 0.5 * size[0], size[1]
    cx, cy = origin[0] + a, origin[1]
    inside = ((pts[:, 0] - cx) / a) ** 2 + ((pts[:, 1] - cy) / b) ** 2 <= 1.0
    return pts[inside]


_SHAPES = {"rectangle": _lattice, "ellipse": _ellipse, "half-ellipse": _half_ellipse}


def _tank(origin, size, d, layers):
    """Wall particles of an open box: left, right and bottom walls with corners."""
    x0, y0 = origin
    w, h = size
    nx = int(round(w / d))
    ny = int(round(h / d))
    gx, gy = np.meshgrid(x0 + (np.arange(-layers, nx + layers) + 0.5) * d,
                         y0 + (np.arange(-layers, ny) + 0.5) * d)
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    inside = (pts[:, 0] > x0) & (pts[:, 0] < x0 + nx * d) & (pts[:, 1] > y0)
    return pts[~inside]


def _tank_faces(name, origin, size):
    x0, y0 = origin
    w, h = size
    return (Wall(f"{name}: left", (x0, y0), (x0, y0 + h), (1.0, 0.0)),
            Wall(f"{name}: bottom", (x0, y0), (x0 + w, y0), (0.0, 1.0)),
            Wall(f"{name}: right", (x0 + w, y0), (x0 + w, y0 + h), (-1.0, 0.0)))


def _block_faces(name, origin, size):
    x0, y0 = origin
    w, h = size
    return (Wall(f"{name}: top", (x0, y0 + h), (x0 + w, y0 + h), (0.0, 1.0)),
            Wall(f"{name}: bottom", (x0, y0), (x0 + w, y0), (0.0, -1.0)),
            Wall(f"{name}: left", (x0, y0), (x0, y0 + h), (-1.0, 0.0)),
            Wall(f"{name}: right", (x0 + w, y0), (x0 + w, y0 + h), (1.0, 0.0)))


#: bytes a run holds per particle, besides its frames (measured 560-690 B by `sphbench perf`)
STATE_BYTES_PER_PARTICLE = 2048
#: bytes per particle and output frame (about ten float64 fields)
FRAME_BYTES_PER_PARTICLE = 80
MAX_STEPS = 10 ** 9


def memory_bytes() -> int:
    """The machine's physical memory (SPHBENCH_MEMORY_BYTES overrides it, e.g. for a worker's share)."""
    import os

    env = os.environ.get("SPHBENCH_MEMORY_BYTES")
    if env:
        return int(float(env))
    try:
        return int(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return 8 * 1024 ** 3


def estimated_particles(run: RunSpec, d: float, layers: int) -> float:
    """Particles the geometry will hold, from the block sizes alone (before any allocation)."""
    geo = run.geometry
    n = 0.0
    for block in geo["fluid"] + geo.get("wall", []):
        n += (block["size"][0] / d + 1) * (block["size"][1] / d + 1)
    for tank in geo.get("tank", []):
        nx, ny = tank["size"][0] / d + 1, tank["size"][1] / d + 1
        n += (nx + 2 * layers) * (ny + layers) - nx * ny
    return n


def check_size(run: RunSpec, d: float, layers: int) -> None:
    """Refuse, before anything is allocated, a scene this machine cannot hold or a run that
    cannot end: the particles and the frames against the memory, the steps against MAX_STEPS."""
    file = str(run.case.path)
    where = "[numerics] spacing" if "resolution" not in run.numerics else "[numerics] resolution"
    n = estimated_particles(run, d, layers)
    mem = memory_bytes()
    if not math.isfinite(n) or n * STATE_BYTES_PER_PARTICLE > 0.5 * mem:
        limit = 0.5 * mem / STATE_BYTES_PER_PARTICLE
        raise CaseError(f"{file}: {where}: the geometry at d = {d:g} m holds about {n:.3g} particles; this machine "
                        f"({mem / 1024 ** 3:.1f} GiB) holds at most {limit:.3g} (a coarser spacing or a smaller geometry)")
    frames = run.time["end"] / run.time["output_interval"] + 1
    if frames * n * FRAME_BYTES_PER_PARTICLE > 0.5 * mem:
        raise CaseError(f"{file}: [time] output_interval: {frames:.3g} frames of about {n:.3g} particles need "
                        f"{frames * n * FRAME_BYTES_PER_PARTICLE / 1024 ** 3:.3g} GiB; this machine has "
                        f"{mem / 1024 ** 3:.1f} GiB (fewer frames: a longer output_interval)")
    steps = run.time["end"] / run.numerics["dt"]
    if steps > MAX_STEPS:
        raise CaseError(f"{file}: [time] end: {steps:.3g} time steps of dt = {run.numerics['dt']:g} s; "
                        f"at most {MAX_STEPS:.0e} (a shorter end or a longer dt)")


def _check_fluid_in_tanks(file: str, geo: dict) -> None:
    """Where the case has tanks, every fluid block lies inside one of them (between its side
    walls, above its floor; a tank is open at the top): a block outside every tank would run
    and report metrics of a fluid falling freely."""
    tanks = geo.get("tank", [])
    if not tanks:
        return
    for i, block in enumerate(geo["fluid"]):
        (bx, by), (bw, bh) = block["origin"], block["size"]
        tol = 1e-9 * max(abs(bx) + abs(bw), abs(by) + abs(bh), 1e-12)
        inside = any(t["origin"][0] - tol <= bx and bx + bw <= t["origin"][0] + t["size"][0] + tol
                     and t["origin"][1] - tol <= by for t in tanks)
        if not inside:
            name = f" ({block['name']!r})" if block.get("name") else ""
            where = "; ".join(f"{t.get('name') or 'tank'}: x in [{t['origin'][0]:g}, {t['origin'][0] + t['size'][0]:g}] m, "
                              f"y >= {t['origin'][1]:g} m" for t in tanks)
            raise CaseError(f"{file}: [[geometry.fluid]] #{i + 1}{name}: the block x in [{bx:g}, {bx + bw:g}] m, "
                            f"y in [{by:g}, {by + bh:g}] m is not inside any tank ({where}); a fluid block must "
                            "lie inside a tank")


def build_scene(run: RunSpec, backend_options: dict | None = None) -> Scene:
    file = str(run.case.path)
    num = run.numerics
    d = float(num["spacing"])
    hk = kernel_scale(num["h_factor"] * d, num["kernel_support"])
    support = 2.0 * hk
    geo = run.geometry
    layers = math.ceil(support / d - 1e-9) if geo["wall_layers"] == "auto" else int(geo["wall_layers"])
    check_size(run, d, layers)

    _check_fluid_in_tanks(file, geo)

    mats = []
    positions, kinds, mat_index, temps, fixed = [], [], [], [], []
    for i, block in enumerate(geo["fluid"]):
        m = materials.get(block["material"], where=f"{file}: [[geometry.fluid]] #{i + 1} material: ")
        if m not in mats:
            mats.append(m)
        shape = _SHAPES[block.get("shape", "rectangle")]
        pts = shape(block["origin"], block["size"], d)
        positions.append(pts)
        kinds.append(np.full(len(pts), FLUID, np.int8))
        mat_index.append(np.full(len(pts), mats.index(m), np.int32))
        temps.append(np.full(len(pts), block.get("temperature", np.nan)))
        fixed.append(np.zeros(len(pts), np.int8))
    faces = []
    for tank in geo.get("tank", []):
        pts = _tank(tank["origin"], tank["size"], d, layers)
        positions.append(pts)
        kinds.append(np.full(len(pts), WALL, np.int8))
        mat_index.append(np.zeros(len(pts), np.int32))
        faces.extend(_tank_faces(tank["name"], tank["origin"], tank["size"]))
        temps.append(np.full(len(pts), tank.get("temperature", np.nan)))
        fixed.append(np.full(len(pts), int(tank.get("thermal") == "fixed"), np.int8))
    for wall in geo.get("wall", []):
        pts = _lattice(wall["origin"], wall["size"], d)
        positions.append(pts)
        kinds.append(np.full(len(pts), WALL, np.int8))
        mat_index.append(np.zeros(len(pts), np.int32))
        faces.extend(_block_faces(wall["name"], wall["origin"], wall["size"]))
        temps.append(np.full(len(pts), wall.get("temperature", np.nan)))
        fixed.append(np.full(len(pts), int(wall.get("thermal") == "fixed"), np.int8))
    pos = np.concatenate(positions)
    kind = np.concatenate(kinds)
    mat = np.concatenate(mat_index)
    # fluid particles must not start inside a wall: drop nothing silently
    fluid = pos[kind == FLUID]
    if len(fluid) == 0:
        raise CaseError(f"{file}: [[geometry.fluid]]: the fluid blocks hold no particle at d = {d:g} m "
                        "(a block smaller than the spacing, or a shape that misses every lattice point)")
    walls = pos[kind == WALL]
    if len(walls):
        from scipy.spatial import cKDTree
        dist, _ = cKDTree(walls).query(fluid)
        if np.any(dist < 0.5 * d):
            raise CaseError(f"{file}: [geometry]: {int(np.sum(dist < 0.5 * d))} fluid particles overlap wall "
                            "particles; fluid blocks must lie inside the tank/walls")
    lattice = lattice_kernel_sum(d, hk)
    rho0 = np.array([mats[k].density for k in mat])
    mass = rho0 * d * d / lattice

    lo = pos.min(axis=0)
    hi = pos.max(axis=0)
    ext = hi - lo
    bounds = (lo[0] - ext[0], hi[0] + ext[0], lo[1] - ext[1], hi[1] + 2 * ext[1])
    g = float(run.physics["gravity"]) if "gravity" in run.physics["modules"] else 0.0
    tilt = math.radians(float(run.physics.get("gravity_angle_deg", 0.0)))
    interval = float(run.time["output_interval"])
    n_out = int(round(run.time["end"] / interval))
    out_times = np.arange(n_out + 1) * interval
    numerics = dict(num)
    numerics["gravity_ramp_time"] = float(run.physics.get("gravity_ramp_time", 0.0))
    numerics["wall_layers"] = layers
    heat = "heat_conduction" in run.physics["modules"]
    if "solidification" in run.physics["modules"]:
        numerics["mushy_interval"] = float(run.physics.get("mushy_interval", 0.0))
        numerics["latent_heat_density"] = run.physics.get("latent_heat_density", "solid")
    return Scene(
        case=run.run_id, position=pos, velocity=np.zeros_like(pos), mass=mass, kind=kind,
        material=mat, materials=tuple(mats), physics=frozenset(run.physics["modules"]),
        gravity=(g * math.sin(tilt), -g * math.cos(tilt)), spacing=d, end_time=float(run.time["end"]), output_times=out_times,
        numerics=numerics, backend_options=dict(backend_options or {}), walls=tuple(faces),
        bounds=tuple(float(b) for b in bounds),
        temperature=np.concatenate(temps) if heat else None,
        wall_thermal=np.concatenate(fixed) if heat else None,
        kernel_scale=hk, wall_layers=layers,
    )
