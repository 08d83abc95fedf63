"""Continuing an interrupted run (``sphbench run --resume``).

A long run stopped by SIGINT or SIGTERM keeps every frame it computed
(``status = "interrupted"``, see ``runner``).  Resuming finds the newest such
result of the same point (same resolved case, backend and options), hands the
backend its last frame as a :class:`~sphbench.solvers.interface.ResumeState` and
joins the frames and per-step diagnostics of both parts into one result.  The
joined result says what it is made of: ``resumed_from`` lists every earlier part
(its run key, revision, source hash, times, steps and wall time), and its wall
time is the sum of the parts' (compilation excluded, as always).

Only what a frame holds can be continued: a backend says whether it can
(``resume_refusal``); isph-numba can, except with heat conduction.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import xarray as xr

from sphbench.solvers.interface import ResumeState, RunOutput, Scene

from .cases import CaseError, RunSpec
from .dataset import kind_codes
from .results import _same_case


class ResumeError(CaseError):
    """There is nothing to resume, or it cannot be resumed."""


def find_interrupted(folder: Path, run: RunSpec, backend: str, options: dict) -> Path:
    """The newest interrupted result in ``folder`` of this point (resolved case, backend and
    backend options as recorded), else :class:`ResumeError`."""
    found = []
    for path in sorted(Path(folder).glob("*.nc")):
        try:
            with xr.open_dataset(path) as ds:
                a = dict(ds.attrs)
        except (OSError, ValueError):
            continue
        if (a.get("status") == "interrupted" and a.get("backend") == backend
                and a.get("run_id") == run.run_id
                and _same_case(str(a.get("resolved_parameters", "")), run.resolved())
                and _same_options(str(a.get("backend_options", "{}")), options)):
            found.append((str(a.get("created_utc", "")), path.stat().st_mtime, path))
    if not found:
        raise ResumeError(f"nothing to resume: no interrupted result of {run.run_id} on {backend} with these "
                          f"options in {folder}; run it without --resume")
    return max(found)[2]


def _same_options(recorded: str, options: dict) -> bool:
    try:
        return json.loads(recorded) == json.loads(json.dumps(options, default=str))
    except (TypeError, ValueError):
        return False


def resume_state(prior: xr.Dataset, scene: Scene, path: Path) -> ResumeState:
    """The last frame of ``prior`` as the state a backend continues from, checked against
    ``scene`` (the same particles, a time before the end)."""
    if prior.sizes.get("particle") != scene.n_particles or not np.array_equal(kind_codes(prior), scene.kind):
        raise ResumeError(f"{path}: its particles are not those of the scene the case now builds "
                          f"({prior.sizes.get('particle')} against {scene.n_particles}); run it again without --resume")
    if prior.sizes.get("time", 0) == 0:
        raise ResumeError(f"{path}: holds no frame to resume from; run it again without --resume")
    last = prior.isel(time=-1)
    t = float(last["time"])
    if t >= scene.end_time:
        raise ResumeError(f"{path}: its last frame is at the case's end time ({t:g} s): nothing left to run")
    xy = np.stack([last["x"].values, last["y"].values], axis=1)
    uv = np.stack([last["u"].values, last["v"].values], axis=1)
    if not (np.all(np.isfinite(xy)) and np.all(np.isfinite(uv))):
        raise ResumeError(f"{path}: its last frame is not finite; run it again without --resume")
    return ResumeState(time=t, position=xy, velocity=uv, density=np.asarray(last["rho"].values, dtype=np.float64))


def join(prior: xr.Dataset, out: RunOutput, path: Path) -> tuple[RunOutput, dict]:
    """The earlier part's frames and diagnostics followed by ``out``'s, and the attributes
    that record the join (``resumed_from``; the summed wall time and steps)."""
    frames = {}
    for name, arr in out.frames.items():
        if name not in prior:
            raise ResumeError(f"{path}: has no frame variable {name!r}, which the resumed run writes")
        frames[name] = np.concatenate([prior[name].values.astype(np.asarray(arr).dtype), arr], axis=0)
    diagnostics = {}
    for name, arr in out.diagnostics.items():
        old = prior[name].values if name in prior and prior[name].dims == ("step",) else np.full(prior.sizes.get("step", 0), np.nan)
        diagnostics[name] = np.concatenate([old, arr])
    info = dict(out.info)
    old_info = {k.removeprefix("info_"): v for k, v in prior.attrs.items() if k.startswith("info_")}
    old_steps = int(prior.attrs.get("steps", prior.sizes.get("step", 0)))
    old_wall = float(prior.attrs.get("wall_time_s", 0.0))
    steps = old_steps + int(info.get("steps", len(out.step_times)))
    info["steps"] = steps
    for key, val in old_info.items():      # the per-phase profile adds up
        if key.startswith("phase_") and key.endswith("_s") and isinstance(val, (int, float, np.number)):
            info[key] = float(info.get(key, 0.0)) + float(val)
    if "correction_iterations" in diagnostics and len(diagnostics["correction_iterations"]):
        it = diagnostics["correction_iterations"]
        info["mean_correction_iterations"] = float(np.nanmean(it))
        info["max_correction_iterations"] = int(np.nanmax(it))
    for key in ("wall_guard_moves_total", "wall_contact_moves_total", "neighbour_rebuilds"):
        if key in info and key in old_info:
            info[key] = int(info[key]) + int(old_info[key])
    if "max_speed" in diagnostics and len(diagnostics["max_speed"]) and "kernel_scale_m" in info:
        dt = float(np.nanmax(diagnostics["dt"])) if "dt" in diagnostics else float("nan")
        info["max_cfl_number"] = float(np.nanmax(diagnostics["max_speed"])) * dt / float(info["kernel_scale_m"])
    earlier = json.loads(str(prior.attrs.get("resumed_from", "[]")))
    earlier.append({"file": Path(path).name, "run_key": prior.attrs.get("run_key"),
                    "git_revision": prior.attrs.get("git_revision"), "source_hash": prior.attrs.get("source_hash"),
                    "start_time_s": float(prior["time"].values[0]) if prior.sizes.get("time") else 0.0,
                    "end_time_s": float(prior["time"].values[-1]) if prior.sizes.get("time") else 0.0,
                    # this part's own steps and wall time (the prior's own attributes sum its parts)
                    "steps": old_steps - sum(int(e["steps"]) for e in earlier),
                    "wall_time_s": old_wall - sum(float(e["wall_time_s"]) for e in earlier),
                    "machine_hostname": prior.attrs.get("machine_hostname"),
                    "created_utc": prior.attrs.get("created_utc")})
    joined = RunOutput(frame_times=np.concatenate([prior["time"].values, out.frame_times]), frames=frames,
                       step_times=np.concatenate([prior["step_time"].values, out.step_times]),
                       diagnostics=diagnostics, info=info)
    return joined, {"resumed_from": earlier, "earlier_wall_time_s": old_wall}
