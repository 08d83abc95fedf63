"""Solidification bookkeeping of any freezing run (no analytic reference): how much
has frozen, where, and whether the heat budget closes.

Functions work on a result dataset alone (variables ``liquid_fraction``,
``mass``, ``kind``, ``x``, ``y``, and the per-step ``energy_imbalance``), so a
case's own reference module (e.g. a freezing flow down a slope) can add them to
its metrics, and plots can use them.

* frozen fraction: the frozen share of the liquid's mass, sum m (1 - f) / sum m,
  over the particles that started as fluid;
* frozen-layer thickness along a wall: the frozen volume per unit length of
  the wall in bins a few spacings wide, sum V (1 - f) / bin width, measured from the
  wall along its normal (the layer's mean thickness, insensitive to how a
  particle is placed in the layer).

Metrics (``compute``)
  frozen_fraction_final      frozen mass fraction at the last frame
  frozen_fraction_max_drop   largest fall of the frozen fraction between frames (0: monotone)
  energy_imbalance_max       max relative imbalance of the enthalpy change against the wall heat
"""
from __future__ import annotations


import numpy as np

from .common import fluid
from ..dataset import run_materials

PARAMETERS: dict[str, str] = {}

#: the metrics ``compute`` returns (the union over its variants; the runner refuses others)
NAMES = frozenset({
    "energy_imbalance_max",
    "frozen_fraction_final",
    "frozen_fraction_max_drop",
})



def frozen_fraction(ds) -> np.ndarray:
    """Frozen mass fraction of the fluid, one value per frame."""
    f = fluid(ds)
    m = f["mass"].values
    return ((1.0 - f["liquid_fraction"].values) * m).sum(axis=1) / m.sum()


def frozen_layer_thickness(ds, frame: int = -1, origin=(0.0, 0.0), direction=(1.0, 0.0),
                           length: float | None = None, bins: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """(s, thickness): frozen volume per unit length along a straight wall starting at
    ``origin`` with unit tangent ``direction``, in bins ``bins`` spacings wide (s the bin
    centres along the wall) [m].  Particles behind the wall or beyond ``length`` are
    left out."""
    f = fluid(ds)
    d = float(ds.attrs["spacing_m"]) * bins
    rho0 = float(run_materials(ds)[0].density)
    vol = f["mass"].values / rho0
    x = f["x"].values[frame] - origin[0]
    y = f["y"].values[frame] - origin[1]
    tx, ty = direction
    s = x * tx + y * ty
    n = -x * ty + y * tx
    frozen = (1.0 - f["liquid_fraction"].values[frame]) * vol
    if length is None:
        length = float(s.max()) + d
    nb = max(int(np.ceil(length / d)), 1)
    keep = (s >= 0) & (s < nb * d) & (n >= -0.5 * d / bins)
    idx = np.floor(s[keep] / d).astype(int)
    thick = np.bincount(idx, weights=frozen[keep], minlength=nb)[:nb] / d
    return (np.arange(nb) + 0.5) * d, thick


def compute(ds, run) -> dict[str, tuple[float, str, str]]:
    ff = frozen_fraction(ds)
    drop = float(max(0.0, -np.min(np.diff(ff)))) if len(ff) > 1 else 0.0
    imb = ds["energy_imbalance"].values if "energy_imbalance" in ds else np.array([np.nan])
    return {
        "frozen_fraction_final": (float(ff[-1]), "1", "frozen mass fraction of the fluid at the last frame"),
        "frozen_fraction_max_drop": (drop, "1", "largest fall of the frozen fraction between frames"),
        "energy_imbalance_max": (float(np.nanmax(imb)), "1",
                                 "max relative imbalance of enthalpy change against wall heat"),
    }
