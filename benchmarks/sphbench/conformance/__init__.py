"""The backend conformance kit: checks every sphbench backend must pass (after
scikit-learn's ``check_estimator``).

From the command line::

    sphbench check BACKEND

From Python::

    from sphbench.conformance import check_backend
    report = check_backend("my-solver")        # a registered name or a backend instance
    print(report); assert report.passed

In a third party's pytest suite, one test per check::

    from sphbench.conformance import parametrize_conformance

    @parametrize_conformance([MySolver()])
    def test_conformance(backend, check):
        check(backend)

A failing check raises :class:`ConformanceError`, whose message starts with the
check's name and says what was wrong.  The checks are in :mod:`.checks` (one
function each, its docstring says what it checks and why its tolerance is
what it is); the scenes they run in :mod:`.scenes`.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

from .checks import CHECKS, ConformanceError, NotApplicable

__all__ = ["CHECKS", "ConformanceError", "NotApplicable", "CheckResult", "ConformanceReport",
           "all_checks", "check_backend", "parametrize_conformance"]


@dataclass
class CheckResult:
    name: str
    status: str            # "pass", "FAIL" or "n/a"
    message: str
    seconds: float


@dataclass
class ConformanceReport:
    backend: str
    results: list[CheckResult] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return all(r.status != "FAIL" for r in self.results)

    @property
    def failed(self) -> list[CheckResult]:
        return [r for r in self.results if r.status == "FAIL"]

    def lines(self) -> list[str]:
        return [f"{r.status:4s} {r.name}: {r.message} ({r.seconds:.1f} s)" for r in self.results]

    def __str__(self) -> str:
        verdict = "conforms" if self.passed else f"FAILS {len(self.failed)} check(s)"
        return "\n".join([*self.lines(), f"{self.backend}: {verdict}"])


def _backend(backend_or_name):
    if isinstance(backend_or_name, str):
        from sphbench.solvers.registry import get
        return get(backend_or_name)
    return backend_or_name


def all_checks(backend_or_name=None) -> list[tuple[str, object]]:
    """(name, check) pairs, in order; ``check(backend)`` returns a summary or raises."""
    return list(CHECKS.items())


def check_backend(backend_or_name, checks=None, on_result=None) -> ConformanceReport:
    """Run the kit (or the named ``checks``) on a backend; never raises for a failed
    check, the report holds the verdicts.  ``on_result(CheckResult)`` is called after each."""
    backend = _backend(backend_or_name)
    names = list(CHECKS) if checks is None else list(checks)
    unknown = [n for n in names if n not in CHECKS]
    if unknown:
        raise ValueError(f"unknown check(s) {', '.join(unknown)}; checks: {', '.join(CHECKS)}")
    report = ConformanceReport(backend=getattr(backend, "name", repr(backend)))
    for n in names:
        t0 = time.perf_counter()
        try:
            status, message = "pass", CHECKS[n](backend)
        except NotApplicable as exc:
            status, message = "n/a", str(exc)
        except ConformanceError as exc:
            status, message = "FAIL", str(exc).removeprefix(f"{n}: ")
        result = CheckResult(n, status, message, time.perf_counter() - t0)
        report.results.append(result)
        if on_result is not None:
            on_result(result)
    return report


def parametrize_conformance(backends):
    """A pytest decorator: one test per (backend, check), with ids 'backend-check'.

    ``backends``: backend instances or registered names.  A check that does not
    apply is reported as skipped."""
    import pytest

    params, ids = [], []
    for b in backends:
        label = b if isinstance(b, str) else getattr(b, "name", repr(b))
        for n, check in CHECKS.items():
            params.append((b, _skipping(check)))
            ids.append(f"{label}-{n}")

    def decorate(test):
        return pytest.mark.parametrize("backend, check", params, ids=ids)(test)

    return decorate


def _skipping(check):
    def run(backend):
        import pytest
        try:
            return check(_backend(backend))
        except NotApplicable as exc:
            pytest.skip(f"{check.__name__}: {exc}")
    run.__name__ = check.__name__
    run.__doc__ = check.__doc__
    return run
