"""`biped-adrc bench --pacing`: the pacing floor of this machine.

The Pacer of the hil loop with nothing in its ticks: no transport, no emulator, no control
work. What it reports -- missed deadlines, period jitter, the latest tick -- is what the
machine's scheduler (and, on a virtual machine, its host) does to a thread that sleeps to
deadlines, so a hil run's figures can be read against it: a missed deadline that the empty
loop shows too is the machine's, not the loop's. With ``--transport`` as well, the floor is
measured first, in the same run.
"""

from __future__ import annotations

import numpy as np

from biped_adrc.errors import ConfigError
from biped_adrc.realtime import Pacer, collector_paused, steal_ms_since, steal_seconds

from .common import format_table, load_average
from .hil import apply_realtime

DEFAULT_RATE_HZ = 1000.0
DEFAULT_DURATION_S = 10.0
COLUMNS = [("rate_hz", "rate[Hz]", ".0f"), ("achieved_rate_hz", "achieved", ".1f"), ("missed_deadlines", "missed", "d"),
           ("period_jitter_p99_ms", "p99.jit[ms]", ".3f"), ("late_over_0_2ms", "late>0.2ms", "d"),
           ("max_lateness_ms", "latest[ms]", ".3f"), ("steal_ms", "steal[ms]", ".0f"), ("ticks", "ticks", "d")]


def add_args(p) -> None:
    p.add_argument("--pacing", action="store_true",
                   help="measure the pacing floor: the hil loop's Pacer with empty ticks at --rate (default "
                        "1000 Hz) for --duration (default 10 s), with --realtime if given")


def selected(args) -> bool:
    return bool(args.pacing)


def measure(rate_hz: float, duration_s: float, priority: int | None) -> dict:
    """Run empty ticks paced at ``rate_hz`` for ``duration_s``; the Pacer's report, with the
    count of ticks that started over 0.2 ms late and the latest start."""
    pacer = Pacer(1.0 / rate_hz, priority=priority)
    stolen = steal_seconds()
    ticks = int(round(duration_s * rate_hz)) + 1
    lateness = np.empty(ticks)
    with collector_paused():           # as loop.run for a paced run
        for k in range(ticks):
            lateness[k] = pacer.wait(k)
    return {**pacer.report(), "rate_hz": rate_hz, "late_over_0_2ms": int(np.sum(lateness > 2e-4)),
            "max_lateness_ms": float(lateness.max() * 1e3), "steal_ms": steal_ms_since(stolen),
            "status": "completed"}


def run(args) -> dict:
    rate = DEFAULT_RATE_HZ if args.rate is None else args.rate
    duration = DEFAULT_DURATION_S if args.duration is None else args.duration
    if not rate > 0:
        raise ConfigError(f"--rate {rate}: must be positive")
    if not duration > 0:
        raise ConfigError(f"--duration {duration}: must be positive")
    row = measure(rate, duration, apply_realtime(args))
    row.update(realtime=bool(args.realtime), load_average=load_average())
    if not args.quiet:
        print(format_table({"pacing": row}, COLUMNS))
    return row
