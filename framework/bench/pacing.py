"""The pacing floor of this machine: the realtime loop's Pacer with nothing in its ticks --
no transport, no emulator, no control work. What it reports (missed deadlines, period
jitter, the latest tick) is what the machine's scheduler (and, on a virtual machine, its
host) does to a thread that sleeps to deadlines, so a realtime run's figures can be read
against it: a missed deadline that the empty loop shows too is the machine's, not the
loop's."""

from __future__ import annotations

import numpy as np

from biped_adrc.core.realtime import Pacer, collector_paused, steal_ms_since, steal_seconds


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
