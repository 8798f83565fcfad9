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


def test_bench_pacing_runs_empty_ticks_at_the_rate_asked(cli, tmp_path):
    """`bench --pacing`: the machine's floor, one row with the Pacer's report (no timing asserted)."""
    import json
    out = tmp_path / "pacing.json"
    res = cli("bench", "--pacing", "--rate", "200", "--duration", "0.2", "--json", out)
    assert res.returncode == 0, res.stderr
    assert "pacing" in res.stdout and "late>0.2ms" in res.stdout
    row = json.loads(out.read_text())["pacing"]
    assert row["ticks"] == 41 and row["rate_hz"] == 200.0 and not row["realtime"]
    assert {"achieved_rate_hz", "missed_deadlines", "period_jitter_p99_ms", "max_lateness_ms", "steal_ms"} <= set(row)
    assert row["steal_ms"] is None or row["steal_ms"] >= 0
    bad = cli("bench", "--pacing", "--duration", "0")
    assert bad.returncode == 2 and "--duration" in bad.stderr and "Traceback" not in bad.stderr


def test_hil_json_has_the_run_metrics_and_the_real_time_figures(cli, tmp_path):
    """Issue 3's hil JSON: simulate's metrics plus rate, jitter, misses, CRC errors, timeouts,
    the safe stop (None: the run completed) and the steal time over the run."""
    import json
    out = tmp_path / "hil.json"
    res = cli("hil", "--transport", "serial", "--emulate", "--duration", "0.2", "--quiet", "--json", out)
    assert res.returncode == 0, res.stderr
    run = json.loads(out.read_text())["run"]
    for key in ("estimation_bound", "tracking_bound", "convergence_time_s", "rms_tracking", "max_abs_u",
                "u_total_variation", "achieved_rate_hz", "period_jitter_p99_ms", "missed_deadlines", "crc_errors",
                "timeouts", "safe_stop", "steal_ms"):
        assert key in run, key
    assert run["safe_stop"] is None and run["ticks"] == 41 and run["crc_errors"] == 0
