"""The machine-load probe behind `sphbench run`'s oversubscription hint and the results'
``machine_busy_cores_at_start``: it sees a core kept busy by another process."""
from __future__ import annotations

import math
import os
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
    assert 0.7 <= busy <= (os.cpu_count() or 1) + 1e-9


def test_no_hint_when_the_user_chose_the_threads(monkeypatch):
    monkeypatch.setenv("NUMBA_NUM_THREADS", "2")
    assert provenance.oversubscription_hint(threads=2) is None


def test_no_hint_for_one_thread(monkeypatch):
    monkeypatch.delenv("NUMBA_NUM_THREADS", raising=False)
    assert provenance.oversubscription_hint(threads=1) is None
