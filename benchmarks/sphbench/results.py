"""Finding result files: the newest result of each (case, run, backend) under a runs folder.

A result file is ``RUNS_DIR/CASE/BACKEND/RUN-KEY.nc`` (:mod:`sphbench.runner`);
the key changes with the code revision, so the same matrix point has one file
per revision (and per override or option set).  "The latest result" of a
point is the newest file (by its ``created_utc``, then its modification time) whose ``run_id`` and
``backend`` attributes are the point's, that was made with no case override (a run with
``--set`` is an experiment, not the point) and, where the caller gives them, from the point's
resolved case (its parameters, physics, numerics, time, geometry, metrics settings and backend
options, as recorded in ``resolved_parameters``: an edited copy of a case file elsewhere with
the same ``[case] name`` writes into the same folder, and must not stand for the point; an edit
that changes none of these, a comment or the ``[benchmark]`` table, keeps the results),
whatever revision made it.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import xarray as xr

from .dataset import metric_names


@dataclass(frozen=True)
class ResultFile:
    path: Path
    case: str
    run_id: str
    backend: str
    options: str                 # the backend options (JSON) the run used
    overrides: str               # the case overrides (--set, JSON) it was made with
    resolved: str                # the resolved case it was made from (JSON)
    created_utc: str
    status: str
    revision: str
    metrics: dict                # name -> value (the scalar metric variables)

    @property
    def age_key(self) -> tuple:
        """Newer sorts larger: creation time (to the second), then the file's modification time."""
        return (self.created_utc, self.path.stat().st_mtime)


def index(runs_dir: Path, case: str) -> list[ResultFile]:
    """Every result file of ``case`` (attributes and metrics only; frames are not read)."""
    out = []
    for path in sorted((Path(runs_dir) / case).glob("*/*.nc")):
        try:
            with xr.open_dataset(path) as ds:
                a = ds.attrs
                out.append(ResultFile(path, str(a["case"]), str(a["run_id"]), str(a["backend"]),
                                      str(a.get("backend_options", "")), str(a.get("case_overrides", "")),
                                      str(a.get("resolved_parameters", "")),
                                      str(a.get("created_utc", "")),
                                      str(a.get("status", "")), str(a.get("git_revision", "")),
                                      {m: float(ds[m]) for m in metric_names(ds)}))
        except (OSError, KeyError, ValueError):   # not a result file (or a foreign one): skip it
            continue
    return out


def made_as_the_case_says(r: ResultFile) -> bool:
    """True when the run had no case override (``--set``, backend options included) of its
    own, as the benchmark matrix runs a point: only such results stand for a matrix point."""
    return r.overrides in ("", "[]")


def latest(runs_dir: Path, case: str, by_options: bool = False,
           resolved: dict[str, dict] | None = None) -> dict[tuple, ResultFile]:
    """(run_id, backend) -> the newest result file made as the case says (no override;
    whatever revision made it; with ``resolved`` (run_id -> the point's resolved case), only a
    result made from that resolved case);
    with ``by_options`` every result counts and the key also holds the backend options and
    the case overrides, so runs made otherwise are kept apart."""
    newest: dict[tuple, ResultFile] = {}
    for r in index(runs_dir, case):
        if not by_options and not made_as_the_case_says(r):
            continue
        if resolved is not None and r.run_id in resolved and not _same_case(r.resolved, resolved[r.run_id]):
            continue
        key = (r.run_id, r.backend, r.options, r.overrides) if by_options else (r.run_id, r.backend)
        if key not in newest or r.age_key > newest[key].age_key:
            newest[key] = r
    return newest


def _same_case(recorded: str, expected: dict) -> bool:
    """Whether a result's ``resolved_parameters`` (JSON) are those of ``expected`` (a
    RunSpec.resolved()), compared as data (as the dataset writes them: JSON, non-JSON values as str)."""
    try:
        return json.loads(recorded) == json.loads(json.dumps(expected, default=str))
    except (TypeError, ValueError):
        return False
