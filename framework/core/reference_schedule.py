"""The reference on the loop's schedule t_k = k T, a block of ticks at a time.

A reference is a function of time alone and the loop's times are known ahead, so the
schedule asks Reference.sample for ``block`` ticks at once (one vectorised evaluation
instead of one Python call a tick) and hands the loop one ReferenceSample a tick, with
a_hold = (v*(t_{k+1}) - v*(t_k)) / T: the mean reference acceleration over the period a
command is held (the feed-forward of eq. 13 for a zero-order hold). Each tick's
(q*, v*, a_hold) is also one contiguous array, ReferenceSample.stacked.
"""

from __future__ import annotations

import numpy as np

from .reference import PhaseReference
from .types import ReferenceSample

BLOCK_TICKS = 512          # free-running (simulation): 2.6 s at 5 ms
BLOCK_TICKS_PACED = 16     # paced (hardware): a block's evaluation stays well inside one period's slack


class ReferenceSchedule:
    def __init__(self, reference, period: float, block: int = BLOCK_TICKS):
        if block < 1:
            raise ValueError(f"block must be at least 1 tick, got {block}")
        self.reference, self.period, self.block = reference, period, int(block)
        self._start, self._len = 0, 0

    def fill(self, k: int) -> None:
        """Evaluate ticks k ... k + block - 1 (and k + block, for the last a_hold)."""
        times = (k + np.arange(self.block + 1)) * self.period
        q, v, a = self.reference.sample(times)
        n = q.shape[1]
        rows = np.empty((self.block, 4 * n))       # a tick's row: [q*, v*, a_hold, a]
        rows[:, :n], rows[:, n:2 * n], rows[:, 3 * n:] = q[:-1], v[:-1], a[:-1]
        np.divide(v[1:] - v[:-1], self.period, out=rows[:, 2 * n:3 * n])
        self._q, self._v, self._hold, self._a = (rows[:, i * n:(i + 1) * n] for i in range(4))
        self._stacked = rows[:, :3 * n]
        self._start, self._len = k, self.block

    def at_tick(self, k: int) -> ReferenceSample:
        i = k - self._start
        if not 0 <= i < self._len:
            self.fill(k)
            i = 0
        return ReferenceSample(self._q[i], self._v[i], self._a[i], self._hold[i], self._stacked[i])


class PhaseSchedule:
    """A PhaseReference on the loop's ticks: each tick's reference from the estimate
    (``needs_state``: the tick calls ``at_state(k, estimate)`` instead of ``at_tick(k)``)."""

    needs_state = True

    def __init__(self, reference: PhaseReference, period: float):
        self.reference, self.period = reference, period
        reference.reset()

    def at_state(self, k: int, est) -> ReferenceSample:
        return self.reference.at_state(k * self.period, est.q, est.v)


def schedule_of(reference, period: float, block: int = BLOCK_TICKS):
    """The schedule a loop asks ``reference`` through: by the estimate for a PhaseReference,
    else by time, a block at a time."""
    if isinstance(reference, PhaseReference):
        return PhaseSchedule(reference, period)
    return ReferenceSchedule(reference, period, block)
