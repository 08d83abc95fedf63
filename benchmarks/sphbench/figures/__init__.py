"""Per-reference comparison figures of the report: one module per reference.

``FIGURES`` maps a case's ``[case] reference`` to a function::

    figures(case, results, out_dir) -> list[(path, caption)]

``case`` is the loaded :class:`~sphbench.cases.Case`, ``results`` the latest
result datasets of the case that finished (status ``ok``; xarray, loaded,
coarsest first), ``out_dir`` the folder the PNGs go in.  The function draws
the case against its reference (profile, front, ...) and returns each
figure's path and a one-sentence caption; it reads the datasets only, never
a backend.  Generic figures (speed against error, convergence, particle
snapshots) are drawn by the report for every case; a reference without an
entry simply gets those.

To add a reference's figures: write ``figures/<reference>.py`` with a
``figures`` function (use :func:`sphbench.plots.save` to write a figure) and
add one line below.
"""
from __future__ import annotations

from . import dam_break, drop, freezing, hydrostatic, impact, sessile, slope, stefan

#: references whose figures also draw the results of other cases: the report loads those
#: cases' latest results and passes them as ``companions`` (figures read datasets only)
COMPANIONS = {"freezing_slope": ("slope",)}

FIGURES = {
    "hydrostatic": hydrostatic.figures,
    "dam_break": dam_break.figures,
    "impact": impact.figures,
    "slope": slope.figures,
    "drop": drop.figures,
    "sessile": sessile.figures,
    "stefan": stefan.figures,
    "freezing": freezing.figures,
    "freezing_slope": freezing.figures,
}
