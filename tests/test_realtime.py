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


METRICS = ("estimation_bound", "tracking_bound", "convergence_time_s", "rms_tracking", "max_abs_u",
           "u_total_variation", "crc_errors", "timeouts", "safe_stop", "clock")
PACING = ("achieved_rate_hz", "period_jitter_p99_ms", "missed_deadlines", "steal_ms")


def test_hil_json_has_the_run_metrics_and_the_real_time_figures(cli, tmp_path):
    """hil's JSON: simulate's metrics plus CRC errors, timeouts, the safe stop (None: the run
    completed) and the clock; on the realtime clock also rate, jitter, misses and the steal
    time over the run (in lockstep there is no pacing to report)."""
    import json
    out = tmp_path / "hil.json"
    res = cli("hil", "--transport", "serial", "--emulate", "--duration", "0.2", "--quiet", "--json", out)
    assert res.returncode == 0, res.stderr
    run = json.loads(out.read_text())["run"]
    assert set(METRICS) <= set(run) and not set(PACING) & set(run)
    assert run["clock"] == "lockstep" and run["safe_stop"] is None and run["ticks"] == 41 and run["crc_errors"] == 0
    assert run["timeouts"] == 0
    res = cli("hil", "--transport", "serial", "--emulate", "--clock", "realtime", "--duration", "0.2", "--quiet",
              "--set", "transport.max_missed=100", "--json", out)
    assert res.returncode == 0, res.stderr
    run = json.loads(out.read_text())["run"]
    assert set(METRICS) <= set(run) and set(PACING) <= set(run)
    assert run["clock"] == "realtime" and run["safe_stop"] is None and run["ticks"] == 41


def test_lockstep_is_refused_on_a_real_port(cli):
    res = cli("hil", "--transport", "serial", "--port", "/dev/ttyACM7", "--set", "transport.clock=\"lockstep\"")
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert "[transport] clock: 'lockstep' is not allowed for this backend" in res.stderr and "'realtime'" in res.stderr
    res = cli("hil", "--transport", "can", "--interface", "socketcan", "--channel", "can9", "--clock", "lockstep")
    assert res.returncode == 2 and "--clock lockstep needs --emulate" in res.stderr
