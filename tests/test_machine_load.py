"""The machine-load probe behind `sphbench run`'s oversubscription hint and the results'
``machine_busy_cores_at_start``: it sees a core kept busy by another process."""
from __future__ import annotations

import math
import subprocess
import sys
import time

from sphbench import provenance


def test_busy_cores_sees_a_spinning_process():
    spin = subprocess.Popen([sys.executable, "-c", "import time\nt = time.time()\nwhile time.time() - t < 3: pass"])
    try:
        time.sleep(0.3)                      # let it start
        busy = provenance.busy_cores(0.5)
    finally:
        spin.kill()
        spin.wait()
    if math.isnan(busy):                     # no /proc/stat on this platform
        return
    assert busy >= 0.7


def test_no_hint_when_the_user_chose_the_threads(monkeypatch):
    monkeypatch.setenv("NUMBA_NUM_THREADS", "2")
    assert provenance.oversubscription_hint(threads=2) is None


def test_no_hint_for_one_thread(monkeypatch):
    monkeypatch.delenv("NUMBA_NUM_THREADS", raising=False)
    assert provenance.oversubscription_hint(threads=1) is None


def test_the_hint_names_the_faster_thread_count(monkeypatch):
    """Two cores, one kept busy by other work, numba on two threads: the hint says one thread;
    with less than half a core busy, or enough free cores, it says nothing."""
    monkeypatch.delenv("NUMBA_NUM_THREADS", raising=False)
    monkeypatch.setattr(provenance.os, "cpu_count", lambda: 2)
    monkeypatch.setattr(provenance, "busy_cores", lambda interval=0.1: 1.0)
    hint = provenance.oversubscription_hint(threads=2)
    assert hint is not None and "NUMBA_NUM_THREADS=1" in hint
    monkeypatch.setattr(provenance, "busy_cores", lambda interval=0.1: 0.4)
    assert provenance.oversubscription_hint(threads=2) is None
    monkeypatch.setattr(provenance.os, "cpu_count", lambda: 8)
    monkeypatch.setattr(provenance, "busy_cores", lambda interval=0.1: 2.0)
    assert provenance.oversubscription_hint(threads=4) is None
    assert "NUMBA_NUM_THREADS=6" in provenance.oversubscription_hint(threads=8)


def test_environment_records_the_load_only_when_asked():
    assert provenance.environment(sample_load=False)["machine_busy_cores_at_start"] is None
