"""The seed's freezing flow down a cold plate (Fig. 8): the slope case's metrics
(:mod:`sphbench.metrics.slope`; its Huppert comparison is only a yardstick here,
Huppert's current does not freeze) with the freezing bookkeeping
(:mod:`sphbench.metrics.freezing`), plus the frozen layer on the plate.

Metrics (beyond those of ``slope`` and ``freezing``)
  frozen_layer_mean_thickness_m  mean frozen-layer thickness over the wetted plate, from the
                                 tank exit to the front, at the last frame [m]
  frozen_fraction_of_wetted_plate  share of the wetted plate's length with a frozen layer at
                                 least half a spacing thick, at the last frame
"""
from __future__ import annotations

import numpy as np

from . import freezing, slope

PARAMETERS = dict(slope.PARAMETERS)
#: the metrics ``compute`` returns (the runner refuses others)
NAMES = slope.NAMES | freezing.NAMES | {"frozen_fraction_of_wetted_plate", "frozen_layer_mean_thickness_m"}


def compute(ds, run) -> dict[str, tuple[float, str, str]]:
    out = slope.compute(ds, run)
    out.update(freezing.compute(ds, run))
    s = slope.setup(ds, run)
    t, xf = slope.front_series(ds)
    pos, th = freezing.frozen_layer_thickness(ds, -1, (0.0, 0.0), (1.0, 0.0))
    wetted = (pos > s["exit_x"]) & (pos < xf[-1])
    d = float(ds.attrs["spacing_m"])
    mean = float(th[wetted].mean()) if wetted.any() else float("nan")
    covered = float(np.mean(th[wetted] >= 0.5 * d)) if wetted.any() else float("nan")
    out["frozen_layer_mean_thickness_m"] = (mean, "m", "mean frozen-layer thickness on the wetted plate, last frame")
    out["frozen_fraction_of_wetted_plate"] = (covered, "1", "share of the wetted plate under a frozen layer >= d/2")
    return out
