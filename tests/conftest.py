"""Test-session guards."""
import os

import pytest

_NUMBA_THREADS = os.environ.get("NUMBA_NUM_THREADS")


@pytest.fixture(autouse=True)
def _numba_threads_unchanged():
    """Keep NUMBA_NUM_THREADS as the session found it.  numba re-reads its
    configuration whenever it compiles a function and refuses a thread count
    other than the one its pool was launched with ('Cannot set NUMBA_NUM_THREADS to
    a different value once the threads have been launched').  A test that changes
    the variable must not break the tests after it.  (The bench once did, through
    distributed's pre-spawn-environ, which writes into this process's environment;
    it now passes the count through the nanny's env instead: distributed_runs.py.)"""
    yield
    if _NUMBA_THREADS is None:
        os.environ.pop("NUMBA_NUM_THREADS", None)
    else:
        os.environ["NUMBA_NUM_THREADS"] = _NUMBA_THREADS
