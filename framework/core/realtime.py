"""A fixed-rate runner for realtime transports (framework/core/clock.py): tick k starts at
t0 + k T on the monotonic clock. Free and lockstep runs never use it.

Waiting is a coarse ``time.sleep`` to SPIN_S (0.2 ms) before the deadline, then a short spin on
``time.perf_counter`` — sleep alone overshoots by up to a scheduler quantum, which would
put the p99 period jitter far above 0.2 ms. Each turn of the spin is a ``time.sleep(0)``,
which releases the interpreter lock (and offers the core to the scheduler): a busy spin
would hold the lock for the whole half millisecond, and any other thread of the process --
a transport's reader, an in-process emulator -- would wait for it. A tick that starts more
than ``late`` after its deadline is a missed deadline; the schedule is not shifted (no
drift), so one late tick does not delay the others.
"""

from __future__ import annotations

import gc
import os
import time
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np

READ_SHARE = 0.75         # a read waits for its answer until this share of the period has passed
SPIN_S = 2e-4            # the sleep wakes within ~0.1 ms of its target once the timer slack is 1 us
TIMER_SLACK_NS = 1000


def fine_timer_slack() -> None:
    """Linux rounds a sleeping thread's wake-up up by its timer slack (50 us by default); 1 us
    for the calling thread. Elsewhere: nothing."""
    try:
        import ctypes
        ctypes.CDLL(None, use_errno=True).prctl(29, TIMER_SLACK_NS, 0, 0, 0)    # PR_SET_TIMERSLACK
    except (OSError, AttributeError):
        pass


def realtime_priority(priority: int = 1) -> str | None:
    """Optional: run this process (and the processes it starts from now on, which inherit it)
    under the SCHED_FIFO real-time policy at ``priority``, so that an ordinary process on the
    same cores cannot preempt a tick. Harmless to the machine: the loop sleeps most of each
    period, and Linux caps real-time tasks at 95 % of each second (sched_rt_runtime_us).
    Returns None on success, else why not (e.g. no permission: CAP_SYS_NICE or an rtprio
    limit is needed)."""
    if not hasattr(os, "sched_setscheduler"):
        return "this system has no SCHED_FIFO"
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, ValueError) as exc:
        return f"SCHED_FIFO priority {priority} refused: {exc}"
    return None


EMULATOR_PRIORITY, LOOP_PRIORITY = 1, 2


@contextmanager
def collector_paused() -> Iterator[None]:
    """The cyclic garbage collector off for a paced run (restored after, if it was on): a
    collection of the older generations stops the loop for 1-3 ms (measured at 1 kHz), and a
    tick makes no reference cycles (none left to collect after a 30-s hardware run);
    reference counting frees everything else."""
    collecting = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if collecting:
            gc.enable()


def steal_seconds() -> float | None:
    """CPU time the hypervisor has taken from this virtual machine since boot, all CPUs
    (Linux /proc/stat 'steal', counted in clock ticks: 10 ms on most kernels); None where it
    is not reported. On a VM a paced run's stalls grow with it: read before and after a run,
    it tells the machine's share of them."""
    try:
        with open("/proc/stat") as f:
            fields = f.readline().split()
        return int(fields[8]) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError, AttributeError):
        return None


def steal_ms_since(start: float | None) -> float | None:
    """Milliseconds stolen since ``start`` (a steal_seconds() reading), or None."""
    now = steal_seconds()
    return None if start is None or now is None else round((now - start) * 1e3, 3)


class Pacer:
    """``priority``: a SCHED_FIFO priority this thread takes at the first tick, once the
    transport is active: the emulators it started run at EMULATOR_PRIORITY (inherited), so
    the loop, like a host on hardware of its own, is never kept off a core by them."""

    def __init__(self, period: float, late: float | None = None, clock=time.perf_counter, sleep=time.sleep,
                 priority: int | None = None):
        if not period > 0:
            raise ValueError(f"period must be positive, got {period}")
        self.period = period
        self.priority = priority
        self.late = period / 2 if late is None else late
        self._clock, self._sleep = clock, sleep
        self.t0: float | None = None
        self.starts: list[float] = []
        self.missed = 0

    def wait(self, k: int) -> float:
        """Block until tick k's deadline; return the lateness (s, >= 0)."""
        now = self._clock()
        if self.t0 is None:
            fine_timer_slack()
            if self.priority is not None:
                realtime_priority(self.priority)
            now = self._clock()
            self.t0 = now
        deadline = self.t0 + k * self.period
        if deadline - now > SPIN_S:
            self._sleep(deadline - now - SPIN_S)
        sleep = self._sleep
        while (now := self._clock()) < deadline:
            sleep(0)                       # releases the interpreter lock; returns within microseconds
        self.starts.append(now)
        lateness = now - deadline
        if lateness > self.late:
            self.missed += 1
        return lateness

    def read_by(self, k: int) -> float:
        """When tick k's read should return (the deadline of Transport.read): READ_SHARE of a period after
        its deadline, which leaves the rest of the period for the control work and the write,
        so that a late answer never delays tick k + 1. On the schedule, not on the tick's
        start, so a late tick gets less patience rather than pushing the next one."""
        return self.t0 + (k + READ_SHARE) * self.period

    def report(self) -> dict:
        """Achieved rate, period jitter (|actual period - T|) median/p99/max, missed deadlines."""
        s = np.asarray(self.starts)
        if len(s) < 2:
            return {"achieved_rate_hz": float("nan"), "period_jitter_p99_ms": float("nan"),
                    "period_jitter_max_ms": float("nan"), "missed_deadlines": self.missed, "ticks": len(s)}
        periods = np.diff(s)
        jitter = np.abs(periods - self.period)
        return {"achieved_rate_hz": float((len(s) - 1) / (s[-1] - s[0])),
                "period_jitter_median_ms": float(np.median(jitter) * 1e3),
                "period_jitter_p99_ms": float(np.percentile(jitter, 99) * 1e3),
                "period_jitter_max_ms": float(np.max(jitter) * 1e3),
                "missed_deadlines": self.missed, "ticks": len(s)}
