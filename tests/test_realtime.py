"""The fixed-rate runner's real-time priorities (apps' --realtime), in a child process so that
the test session itself never runs under SCHED_FIFO."""

import os
import subprocess
import sys

import pytest

CHILD = """
import os
from biped_adrc.realtime import EMULATOR_PRIORITY, LOOP_PRIORITY, Pacer, realtime_priority
why = realtime_priority(EMULATOR_PRIORITY)
if why is not None:
    print("refused", why)
    raise SystemExit
import time
pid = os.fork()
if pid == 0:                       # started before the first tick, like an emulator
    time.sleep(0.2)
    print("child", os.sched_getscheduler(0) == os.SCHED_FIFO, os.sched_getparam(0).sched_priority, flush=True)
    os._exit(0)
pacer = Pacer(0.001, priority=LOOP_PRIORITY)
pacer.wait(0)
pacer.wait(1)
print("loop", os.sched_getscheduler(0) == os.SCHED_FIFO, os.sched_getparam(0).sched_priority, flush=True)
os.waitpid(pid, 0)
"""


@pytest.mark.skipif(not hasattr(os, "sched_setscheduler"), reason="no SCHED_FIFO on this system")
def test_the_loop_runs_one_priority_above_the_emulators_it_started():
    out = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, timeout=30)
    assert out.returncode == 0, out.stderr
    if out.stdout.startswith("refused"):
        pytest.skip(f"this machine does not grant SCHED_FIFO (a permission, not a tool): {out.stdout}")
    lines = dict(line.split(" ", 1) for line in out.stdout.strip().splitlines())
    assert lines["loop"] == "True 2" and lines["child"] == "True 1", out.stdout
