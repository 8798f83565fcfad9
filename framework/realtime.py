"""A fixed-rate runner for hardware transports: tick k starts at t0 + k T on the monotonic
clock. The simulator never uses it (it is free-running and never reads the clock).

Waiting is a coarse ``time.sleep`` to ~0.5 ms before the deadline, then a short spin on
``time.perf_counter`` — sleep alone overshoots by up to a scheduler quantum, which would
put the p99 period jitter far above 0.2 ms. A tick that starts more than ``late`` after its
deadline is a missed deadline; the schedule is not shifted (no drift), so one late tick
does not delay the others.
"""

from __future__ import annotations

import time

import numpy as np

SPIN_S = 5e-4


class Pacer:
    def __init__(self, period: float, late: float | None = None, clock=time.perf_counter, sleep=time.sleep):
        if not period > 0:
            raise ValueError(f"period must be positive, got {period}")
        self.period = period
        self.late = period / 2 if late is None else late
        self._clock, self._sleep = clock, sleep
        self.t0: float | None = None
        self.starts: list[float] = []
        self.missed = 0

    def wait(self, k: int) -> float:
        """Block until tick k's deadline; return the lateness (s, >= 0)."""
        now = self._clock()
        if self.t0 is None:
            self.t0 = now
        deadline = self.t0 + k * self.period
        if deadline - now > SPIN_S:
            self._sleep(deadline - now - SPIN_S)
        while (now := self._clock()) < deadline:
            pass
        self.starts.append(now)
        lateness = now - deadline
        if lateness > self.late:
            self.missed += 1
        return lateness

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
