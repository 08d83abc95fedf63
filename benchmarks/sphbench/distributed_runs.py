"""Running the matrix as independent tasks on a dask.distributed cluster.

* The cluster: by default an embedded ``LocalCluster`` of worker *processes*
  (numba releases the GIL but its thread pool is per process); with
  ``scheduler="tcp://HOST:PORT"`` (or the environment variable
  ``SPHBENCH_SCHEDULER``) an existing cluster, whose workers must have
  sphbench installed (the same checkout, so that run keys agree).
* No oversubscription: numba's worker threads spin while they wait, so two
  processes with two threads each on two cores slow each other down several
  times.  The local cluster therefore gives every worker process
  ``NUMBA_NUM_THREADS = cores / workers`` (set when it is spawned) and
  one task at a time.  The default layout, one worker per core with one numba
  thread each, was measured against one worker with every core's threads (see
  docs/benchmark_matrix.md).
* Tasks: one per matrix point.  A worker runs :func:`sphbench.runner.run_one`
  into a scratch folder and sends the netCDF file back as bytes; the client
  writes it (atomically) under ``runs_dir``, so workers need no shared disk.
  A run that fails (any exception, a dead worker) is recorded with its
  diagnostic and the others go on; a run that blows up keeps its partial
  result (status ``blew-up``).
* Reuse: a point whose result file already exists under its content address
  (the run key: resolved parameters, backend, options, git revision, source
  hash) is not run again unless ``force``.
* Progress: runs done / total, failures, elapsed, the remaining time estimated
  from the particle-steps still to do, and the runs in progress.
"""
from __future__ import annotations

import contextlib
import json
import os
import sys
import tempfile
import time
import traceback
from dataclasses import asdict, dataclass, field
from pathlib import Path

from .matrix import MatrixPoint, Skipped
from .runner import StopOnSignal

SCHEDULER_ENV = "SPHBENCH_SCHEDULER"
LEDGER = "last_bench.json"          # under runs_dir: what the last `sphbench bench` ran and how it went


@dataclass
class Outcome:
    """What became of one matrix point."""

    case: str
    run_id: str
    backend: str
    status: str                     # ok, blew-up, metrics-failed, failed
    message: str = ""
    path: str = ""                  # result file ('' if the run left none)
    reused: bool = False
    wall_time_s: float = float("nan")
    particle_steps: int = 0
    metrics: dict = field(default_factory=dict)


# ---------------------------------------------------------------- the task (runs on a worker)

PROGRESS_TOPIC = "sphbench-progress"   # worker events: {"key": task key, "fraction": simulated time done}


STOPPED = "the bench was stopped (a signal)"


def _progress_events(stop_event: str | None = None, every: float = 5.0, poll: float = 1.0):
    """A run_one progress callback that logs the fraction done as a worker event, now and
    then, and stops the run (:class:`RunInterrupted`: it keeps its frames) once the bench
    has set the Dask event named ``stop_event``."""
    from distributed import Event, get_worker

    worker = get_worker()
    key = worker.get_current_task()
    stop = Event(stop_event) if stop_event else None
    last = [0.0, time.monotonic()]

    def report(t: float, end: float, message: str = "") -> None:
        now = time.monotonic()
        if now - last[0] >= every and end > 0:
            last[0] = now
            worker.log_event(PROGRESS_TOPIC, {"key": str(key), "fraction": min(t / end, 1.0)})
        asked = SIGNALLED["signum"] is not None      # this worker process had the signal too
        if not asked and stop is not None and now - last[1] >= poll:
            last[1] = now
            asked = stop.is_set()
        if asked:
            from sphbench.solvers.interface import RunInterrupted

            raise RunInterrupted(f"interrupted at t = {t:.6g} s: {STOPPED}", time=t)
    return report


def _stop_was_asked(stop_event: str | None) -> bool:
    from distributed import Event

    return SIGNALLED["signum"] is not None or (bool(stop_event) and Event(stop_event).is_set())


SIGNALLED: dict = {"signum": None}     # in a worker process of the embedded cluster: the signal it had


class _StopRunsOnSignal:
    """A worker plugin of the embedded cluster: its worker processes share the bench's process
    group, so that Ctrl-C in a terminal (or a SIGTERM to the group) reaches them too, and
    Python's default handlers would end them with their runs.  Here the first SIGINT or
    SIGTERM only asks the worker's run to stop at its next progress call, as the bench's event
    does (the run keeps its frames and is sent back); a second ends the process as before."""

    name = "sphbench-stop-runs-on-signal"

    def setup(self, worker):
        import signal
        import threading

        if threading.current_thread() is not threading.main_thread():
            return                                    # (signals are the main thread's alone)

        def handle(signum, frame):
            if SIGNALLED["signum"] is not None:       # the second: end the process, as before
                signal.signal(signum, signal.SIG_DFL)
                os.kill(os.getpid(), signum)
                return
            SIGNALLED["signum"] = signum

        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, handle)


def _worker_plugin():
    from distributed.diagnostics.plugin import WorkerPlugin

    class StopRunsOnSignal(_StopRunsOnSignal, WorkerPlugin):    # (distributed imported only here)
        pass

    return StopRunsOnSignal()


def run_point(run, backend: str, numba_threads: int | None = None, stop_event: str | None = None) -> dict:
    """Run one matrix point on this worker; never raises.  Returns the outcome fields
    and the result file's bytes (``netcdf``) and its path under a runs folder (``relpath``).
    ``stop_event``: the name of the Dask event by which the bench asks its runs to stop."""
    try:
        limit_numba_threads(numba_threads)    # also on an existing cluster (None: no limit)
        from .runner import run_one

        try:
            if _stop_was_asked(stop_event):   # queued when the bench was stopped: not started
                return {"status": "interrupted", "message": f"not started: {STOPPED}"}
            progress = _progress_events(stop_event)
        except (ValueError, ImportError):     # not inside a dask task (e.g. called directly)
            progress = False
        with tempfile.TemporaryDirectory(prefix="sphbench-task-") as tmp:
            res = run_one(run, backend, out_dir=Path(tmp), progress=progress)
            data = res.path.read_bytes()
            rel = str(res.path.relative_to(tmp))
        return {"status": res.status, "message": res.message, "relpath": rel, "netcdf": data,
                "wall_time_s": res.wall_time_s, "metrics": dict(res.metrics)}
    except BaseException as exc:  # noqa: BLE001 -- a task reports its failure, it does not kill the matrix
        from sphbench.solvers.interface import BackendError

        from .cases import CaseError

        out = {"status": "failed", "message": f"{type(exc).__name__}: {exc}"}
        if not isinstance(exc, (BackendError, CaseError)):   # those say what is wrong; others need the place
            out["traceback"] = "".join(traceback.format_exception(exc)[-3:]).strip().replace("\n", " | ")
        return out


def limit_numba_threads(n: int | None) -> None:
    """Use at most ``n`` numba threads in this process (``None``: as many as it has), and
    keep numba able to compile.

    numba reads NUMBA_NUM_THREADS when it is imported and again, through
    ``reload_config``, at every compilation; if the variable then differs from the
    count its thread pool was launched with, the compilation fails ("Cannot set
    NUMBA_NUM_THREADS to a different value once the threads have been launched").
    A worker that imported numba before its nanny's ``env`` was applied (a spawned
    worker re-imports the parent's main module: the sphbench CLI imports numba) holds
    the default count while the variable says ``n``: on a fresh numba cache every
    run then failed in its first compilation.  So the variable is set back to the
    count numba holds, and the use is limited with ``set_num_threads``."""
    import numba

    held = numba.config.NUMBA_NUM_THREADS
    os.environ["NUMBA_NUM_THREADS"] = str(held)
    if n:
        numba.set_num_threads(max(1, min(n, held)))


@contextlib.contextmanager
def _environ(**values: str):
    """Set environment variables for the block only (what spawned processes inherit)."""
    saved = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


# ---------------------------------------------------------------- the cluster

def default_layout(cores: int | None = None) -> tuple[int, int]:
    """(worker processes, numba threads per worker) of the embedded cluster: one worker
    per core, one numba thread each (measured best throughput; see the module docstring)."""
    cores = cores or os.cpu_count() or 1
    return cores, 1


@contextlib.contextmanager
def cluster_client(scheduler: str | None = None, workers: int | None = None, numba_threads: int | None = None):
    """A ``distributed.Client``: on ``scheduler`` (or ``$SPHBENCH_SCHEDULER``) if given,
    else on an embedded LocalCluster of ``workers`` processes with ``numba_threads`` each.
    Yields (client, description, numba_threads for the tasks or None)."""

    from distributed import Client, LocalCluster

    address = scheduler or os.environ.get(SCHEDULER_ENV, "")
    if address:
        from .errors import CaseError

        try:
            client = Client(address, timeout="30s")
        except (ValueError, OSError, TimeoutError) as exc:
            raise CaseError(f"--scheduler / ${SCHEDULER_ENV} {address!r}: no Dask scheduler reached there "
                            f"({type(exc).__name__}: {exc}); give tcp://HOST:PORT of a running one") from None
        with client:
            n = len(client.scheduler_info(n_workers=-1).get("workers", {}))
            yield client, f"existing cluster at {address} ({n} workers)", None
        return
    w0, t0 = default_layout()
    workers = workers or w0
    numba_threads = numba_threads or max(t0 if workers == w0 else (os.cpu_count() or 1) // workers, 1)
    # NUMBA_NUM_THREADS must be in a worker's environment before it imports numba, i.e. when
    # it is spawned (a spawned worker re-imports the parent's main module, and the sphbench CLI
    # imports numba).  The nanny's `env` is applied too late for that, and "pre-spawn-environ"
    # is written into *this* process's os.environ and left there (numba in this process then
    # refuses to compile: 28 tests failed that way on a clean clone).  So the variable is set
    # here only while the workers are spawned, and every task still aligns it with numba's own
    # count (limit_numba_threads): a worker the nanny restarts later then still compiles and
    # uses one thread, though its (idle) pool has the machine's count.
    with tempfile.TemporaryDirectory(prefix="sphbench-dask-") as scratch:
        with _environ(NUMBA_NUM_THREADS=str(numba_threads)):
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                                   worker_dashboard_address=None, local_directory=scratch, silence_logs=40,
                                   env={"NUMBA_NUM_THREADS": str(numba_threads)})
        with cluster, Client(cluster) as client:
            client.register_plugin(_worker_plugin())
            yield client, (f"embedded LocalCluster: {workers} worker process(es) x 1 task, "
                           f"{numba_threads} numba thread(s) each"), numba_threads


# ---------------------------------------------------------------- the matrix

def _fmt(seconds: float) -> str:
    if seconds != seconds:   # NaN
        return "?"
    m, s = divmod(int(round(seconds)), 60)
    return f"{m}m{s:02d}s" if m else f"{s}s"


def planned_path(point: MatrixPoint, runs_dir: Path) -> Path:
    """Where run_one would write this point's result with the code as it is here."""
    from sphbench.solvers import registry

    from .runner import result_path, run_key

    backend = registry.get(point.backend)
    options = dict(point.run.case.backend_options.get(backend.name, {}))
    return result_path(point.run, backend.name, run_key(point.run, backend.name, backend.version, options), runs_dir)


def _write_bytes(data: bytes, path: Path) -> None:
    from .dataset import output_mode, remove_stale_temporaries

    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.chmod(tmp, output_mode())
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def is_complete(path: Path) -> bool:
    """A result file that may be reused: readable, past the stage where the run is written
    before its metrics (status ``incomplete``: a run killed between the two), and not a run
    that was asked to stop (``interrupted``: the next bench runs it again)."""
    import xarray as xr

    try:
        with xr.open_dataset(path) as ds:
            return str(ds.attrs.get("status", "")) not in ("", "incomplete", "interrupted")
    except (OSError, ValueError):
        return False


def _reused(point: MatrixPoint, path: Path, cost: int) -> Outcome:
    import xarray as xr

    from .dataset import metric_names

    with xr.open_dataset(path) as ds:
        return Outcome(point.case, point.run.run_id, point.backend, str(ds.attrs.get("status", "ok")),
                       str(ds.attrs.get("status_message", "")), str(path), True,
                       float(ds.attrs.get("wall_time_s", float("nan"))), cost,
                       {m: float(ds[m]) for m in metric_names(ds)})


@contextlib.contextmanager
def _signals_held():
    """SIGINT and SIGTERM held back (delivered after the block) in the main thread."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    held = {signal.SIGINT, signal.SIGTERM}
    signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, held)


class StopBench(StopOnSignal):
    """While the bench waits for its runs (the main thread), SIGINT and SIGTERM ask it to
    stop: every run in progress stops at its next progress call and keeps its frames (status
    ``interrupted``), the queued ones do not start, the ledger is written and the embedded
    cluster is shut down in order (the default SIGTERM ended the bench at once: the runs in
    progress lost, no ledger).  A second signal stops waiting at once; the runs not back are recorded as
    interrupted.  (A run's own :class:`~sphbench.runner.StopOnSignal`, with the bench's messages.)"""

    def _handle(self, signum, frame):
        import signal

        if self.signum is not None:           # the second one: stop waiting now (a third: Python's own)
            self.__exit__()
            raise KeyboardInterrupt
        self.signum = signum
        print(f"sphbench: {signal.Signals(signum).name}: stopping the runs in progress at their next frame, "
              f"keeping what they computed (again to stop at once)", file=sys.stderr, flush=True)


def execute(points: list[MatrixPoint], client, runs_dir: Path, force: bool = False,
            numba_threads: int | None = None, stream=sys.stderr, heartbeat: float = 30.0,
            stop: StopBench | None = None, poll: float = 1.0) -> list[Outcome]:
    """Run ``points`` on ``client`` (reusing results already under ``runs_dir`` unless
    ``force``); every point gets an :class:`Outcome`, failures included.  ``stop``: a
    :class:`StopBench` whose signal stops the runs (each keeps its frames)."""
    from distributed import Event, wait

    runs_dir = Path(runs_dir)
    t0 = time.perf_counter()
    outcomes: dict[int, Outcome] = {}
    costs = {}
    futures = {}
    to_run = []
    for i, p in enumerate(points):
        try:
            costs[i] = p.particle_steps()
            path = planned_path(p, runs_dir)
        except Exception as exc:  # noqa: BLE001 -- e.g. a geometry error in one sweep point
            outcomes[i] = Outcome(p.case, p.run.run_id, p.backend, "failed", f"{type(exc).__name__}: {exc}")
            continue
        if path.exists() and not force and is_complete(path):
            outcomes[i] = _reused(p, path, costs[i])
            continue
        to_run.append((i, path))
    # The costliest first, so the longest run does not start last.  Submitted in that order
    # too: the scheduler hands the first tasks to idle workers as they arrive (up to two per
    # one-thread worker), before a later, costlier submission's priority is seen.
    stop_event = f"sphbench-stop-{os.getpid()}-{time.time_ns()}"
    if stop is not None and stop.signum is not None:      # stopped before anything was submitted
        for i, _ in to_run:
            outcomes[i] = Outcome(points[i].case, points[i].run.run_id, points[i].backend, "interrupted",
                                  f"not started: {STOPPED}", particle_steps=costs.get(i, 0))
        to_run = []
    for i, path in sorted(to_run, key=lambda item: -costs[item[0]]):
        p = points[i]
        key = f"sphbench-{p.label}-{path.stem.rsplit('-', 1)[-1]}-{time.time_ns()}"
        futures[client.submit(run_point, p.run, p.backend, numba_threads, stop_event, key=key, pure=False,
                              priority=costs[i])] = i
    total = len(points)
    todo_cost = sum(costs.get(i, 0) for i in futures.values())
    print(f"matrix: {total} runs, {len(outcomes)} reused or refused, {len(futures)} to run "
          f"({todo_cost:.3g} particle-steps)", file=stream, flush=True)
    labels = {f.key: points[i].label for f, i in futures.items()}
    done_cost = 0
    pending = set(futures)
    said = time.perf_counter()
    stopping = False
    try:
        while pending:
            if stop is not None and stop.signum is not None and not stopping:
                stopping = True
                Event(stop_event, client=client).set()
            try:
                done, pending = wait(list(pending), timeout=poll, return_when="FIRST_COMPLETED")
            except TimeoutError:            # nothing finished: on to the heartbeat
                done = set()
            for fut in done:
                i = futures[fut]
                p = points[i]
                try:
                    r = fut.result()
                except KeyboardInterrupt:     # a second signal while the result came in
                    raise
                except BaseException as exc:  # noqa: BLE001 -- e.g. KilledWorker
                    r = {"status": "failed", "message": f"{type(exc).__name__}: {exc}"}
                path = ""
                if r.get("netcdf"):
                    target = runs_dir / r["relpath"]
                    if r["status"] == "interrupted" and target.exists() and is_complete(target):
                        # (--force: the partial frames do not replace the complete result of the point)
                        r["message"] = r.get("message", "") + f"; its frames not kept: {target} is complete"
                    else:
                        with _signals_held():         # a result that came back is written whole
                            _write_bytes(r["netcdf"], target)
                        path = str(target)
                outcomes[i] = Outcome(p.case, p.run.run_id, p.backend, r["status"],
                                      r.get("message", "") + (f" [{r['traceback']}]" if r.get("traceback") else ""),
                                      path, False, float(r.get("wall_time_s", float("nan"))), costs.get(i, 0),
                                      r.get("metrics", {}))
                done_cost += costs.get(i, 0)
                o = outcomes[i]
                print(f"  {p.label}: {o.status}" + (f" ({o.message})" if o.message else "")
                      + (f", {o.wall_time_s:.0f} s" if o.wall_time_s == o.wall_time_s else ""), file=stream, flush=True)
            if not done and time.perf_counter() - said < heartbeat:
                continue
            said = time.perf_counter()
            elapsed = said - t0
            try:   # (worker time, fraction done) of each run in progress, as the workers reported them
                events = client.get_events(PROGRESS_TOPIC)
            except Exception:  # noqa: BLE001 -- progress is best effort
                events = ()
            reports: dict[str, list] = {}
            for stamp, msg in events:
                reports.setdefault(msg["key"], []).append((stamp, msg["fraction"]))
            fractions = {k: v[-1][1] for k, v in reports.items()}
            partly = sum(costs.get(futures[f], 0) * fractions.get(str(f.key), 0.0) for f in pending)
            worked = done_cost + partly
            # the work left at the matrix's rate so far, but no less than what the slowest running
            # run needs at its own rate (the last runs of a matrix leave workers idle)
            # (no estimate before 2 % of the work is done: the start is mostly compilation)
            guesses = [elapsed * (todo_cost - worked) / worked] if worked > 0.02 * todo_cost else []
            for f in pending:
                r = reports.get(str(f.key), [])
                if len(r) >= 2 and r[-1][1] > r[0][1]:
                    guesses.append((1.0 - r[-1][1]) * (r[-1][0] - r[0][0]) / (r[-1][1] - r[0][1]))
            remaining = max(guesses) if guesses else float("nan")
            try:
                running = [labels.get(k, str(k)) + (f" ({100 * fractions[k]:.0f} %)" if k in fractions else "")
                           for keys in client.run(_executing).values() for k in keys]
            except Exception:  # noqa: BLE001 -- progress is best effort
                running = []
            failed = sum(o.status != "ok" for o in outcomes.values())
            print(f"[{len(outcomes)}/{total} done, {failed} not ok] elapsed {_fmt(elapsed)}, remaining ~{_fmt(remaining)}"
                  + (f"; running: {', '.join(running)}" if running and pending else ""), file=stream, flush=True)
    except KeyboardInterrupt:           # a second signal: stop waiting
        try:   # the runs abandoned must not go on (on an existing cluster nothing else ends them)
            Event(stop_event, client=client).set()
            client.cancel(list(futures))
        except Exception:  # noqa: BLE001 -- best effort: the cluster may be going down
            pass
        for i in futures.values():
            if i not in outcomes:
                outcomes[i] = Outcome(points[i].case, points[i].run.run_id, points[i].backend, "interrupted",
                                      f"not back when the bench stopped waiting: {STOPPED} twice",
                                      particle_steps=costs.get(i, 0))
    return [outcomes[i] for i in range(total)]


def _executing(dask_worker) -> list:
    """The keys a worker is executing now (not those merely queued on it)."""
    return sorted(str(ts.key) for ts in dask_worker.state.executing)


def write_ledger(outcomes: list[Outcome], skipped: list[Skipped], runs_dir: Path, info: dict) -> Path:
    """What the last bench ran (with failures that left no result file) and what it skipped."""
    path = Path(runs_dir) / LEDGER
    path.parent.mkdir(parents=True, exist_ok=True)
    blob = json.dumps({**info, "outcomes": [asdict(o) for o in outcomes],
                       "skipped": [asdict(s) for s in skipped]}, indent=1, default=str)
    _write_bytes(blob.encode(), path)
    return path


def read_ledger(runs_dir: Path) -> dict:
    path = Path(runs_dir) / LEDGER
    return json.loads(path.read_text()) if path.is_file() else {}
