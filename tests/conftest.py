"""Test-session guards."""
import os

import pytest

_NUMBA_THREADS = os.environ.get("NUMBA_NUM_THREADS")


@pytest.fixture(autouse=True)
def _numba_threads_unchanged():
    """Keep NUMBA_NUM_THREADS as the session found it.  numba re-reads its
    configuration whenever it compiles a function and refuses a thread count
    other than the one its pool was launched with; a Dask LocalCluster started by
    a test puts the workers' count (1) into this process's environment while it
    spawns them (distributed.nanny.pre-spawn-environ), and a later test that
    compiles a new function then failed with 'Cannot set NUMBA_NUM_THREADS to a
    different value once the threads have been launched' (seen on a clean clone
    with the default 2 threads, 28 tests)."""
    yield
    if _NUMBA_THREADS is None:
        os.environ.pop("NUMBA_NUM_THREADS", None)
    else:
        os.environ["NUMBA_NUM_THREADS"] = _NUMBA_THREADS
