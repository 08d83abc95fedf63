"""The tiny scenes the conformance checks run, built from case text through the
harness (``sphbench.cases`` -> ``sphbench.scene_builder``), exactly as a case
file would be.

Each scene has a few hundred particles and runs for tens of steps, so that the
whole kit takes seconds on a compiled backend.  ``numerics.dt`` is the fixed
step of fixed-step backends (an adaptive backend may treat it as its largest
step).  All scenes use water.
"""
from __future__ import annotations


import numpy as np

from sphbench.solvers.interface import FLUID, Scene

from ..cases import case_from_text
from ..scene_builder import build_scene

#: modules a kit scene can switch on (the others are not exercised by this kit)
SCENE_MODULES = ("gravity", "viscosity", "free_surface", "surface_tension")

_COLLAPSE = """
[case]
name = "conformance_collapse"
description = "A water column 1 x 2 a, centred on x = 0, collapsing in a tank 6 a wide."
[parameters]
a = 0.02
[[geometry.fluid]]
material = "water"
origin = ["-a / 2", 0.0]
size = ["a", "2 * a"]
[[geometry.tank]]
origin = ["-3 * a", 0.0]
size = ["6 * a", "3 * a"]
[physics]
modules = {modules}
[numerics]
resolution = 8
resolution_length = "a"
dt = 2.0e-4
[time]
end = 0.03
output_interval = 0.01
"""

_PATCH = """
[case]
name = "conformance_patch"
description = "A free square patch of water, {size} m wide, no walls."
[parameters]
L = {size}
[[geometry.fluid]]
material = "water"
origin = [0.0, 0.0]
size = ["L", "L"]
[physics]
modules = {modules}
[numerics]
resolution = 10
resolution_length = "L"
dt = 2.0e-4
[time]
end = {end}
output_interval = {interval}
"""

#: the collapse starts with a gentle mirror-symmetric spreading u = U x / a, so that it
#: moves (and has a speed scale) also with gravity off
COLLAPSE_SPREAD_SPEED = 0.05      # m/s at x = a
#: internal motion of the patch: a smooth, non-uniform field with non-zero net momentum
PATCH_SPEED = 0.1                  # m/s


def _modules(mods) -> str:
    return "[" + ", ".join(f'"{m}"' for m in sorted(mods)) + "]"


THERMAL_MODULES = ("heat_conduction", "solidification")


def _thermal(text: str) -> str:
    """With a thermal module on, the case must give temperatures: the fluid at 20 C,
    every wall insulated (a scene without a temperature difference)."""
    if not any(f'"{m}"' in text for m in THERMAL_MODULES):
        return text
    out = []
    section = ""
    for line in text.splitlines():
        out.append(line)
        if line.startswith("[["):
            section = line
        if line.startswith("size") and section == "[[geometry.fluid]]":
            out.append("temperature = 293.15")
        elif line.startswith("size") and section in ("[[geometry.tank]]", "[[geometry.wall]]"):
            out.append('thermal = "insulated"')
    return "\n".join(out) + "\n"


def _build(text: str, backend_options: dict | None = None) -> Scene:
    (run,) = case_from_text(_thermal(text), "conformance_scene.toml").runs()
    return build_scene(run, backend_options)


def collapse(modules, backend_options: dict | None = None) -> Scene:
    """The symmetric collapse: 128 fluid and ~600 wall particles, 0.03 s."""
    scene = _build(_COLLAPSE.format(modules=_modules(modules)), backend_options)
    a = 0.02
    fluid = scene.kind == FLUID
    scene.velocity[fluid, 0] = COLLAPSE_SPREAD_SPEED * scene.position[fluid, 0] / a
    return scene


def patch(modules, velocity=(0.0, 0.0), internal: bool = True, end: float = 0.01, interval: float = 0.005,
          size: float = 0.02) -> Scene:
    """A free patch (100 particles), optionally with the internal field
    u = U (1 + sin(pi y/L)) / 2, v = U sin(pi x/L) / 2 (smooth, non-uniform, net momentum
    not zero) and a uniform ``velocity`` added."""
    scene = _build(_PATCH.format(modules=_modules(modules), end=end, interval=interval, size=size))
    x, y = scene.position[:, 0], scene.position[:, 1]
    if internal:
        scene.velocity[:, 0] = 0.5 * PATCH_SPEED * (1.0 + np.sin(np.pi * y / size))
        scene.velocity[:, 1] = 0.5 * PATCH_SPEED * np.sin(np.pi * x / size)
    scene.velocity += np.asarray(velocity, dtype=float)
    return scene


def mirror_partners(scene: Scene) -> np.ndarray:
    """index of each particle's mirror image in x = 0 (the collapse is symmetric)."""
    d = scene.spacing
    key = {(round(x / d * 2), round(y / d * 2)): i for i, (x, y) in enumerate(scene.position)}
    return np.array([key[(-round(x / d * 2), round(y / d * 2))] for x, y in scene.position])
