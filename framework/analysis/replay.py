"""Observers replayed on a recorded run: every observer sees the same measurements and the
same applied inputs, so their estimation errors compare on one trajectory (as the paper's
Fig. 2 compares the GPI and super-twisting estimates of one closed-loop run).

The replay runs the loop's own Tick (framework/core/tick.py) with the recorded measurements as
its read and the recorded applied commands as its law, so a missing (NaN) sample is
predicted from the replayed observer's estimate exactly as the loop predicts it.
"""

from __future__ import annotations

import numpy as np

from ..core.logs.runlog import RunLog
from ..core.tick import Tick
from ..core.types import Measurement, ReferenceSample
from .metrics import WINDOW_S, estimation_norm, ultimate_bound


class Recorded:
    """A run log as a tick's measurements, reference and law: tick k reads row k and applies
    the command the run applied at row k (its saturation is the identity on it)."""

    def __init__(self, log: RunLog):
        self.t, self.y, self.u = log["t"], log["y"], log["u"]
        self.q_ref, self.v_ref, self.a_ref = log["q_ref"], log["v_ref"], log["a_ref"]
        self.row = -1

    def read(self, deadline=None) -> Measurement:
        self.row += 1
        return Measurement(float(self.t[self.row]), self.y[self.row])

    def at_tick(self, k: int) -> ReferenceSample:
        return ReferenceSample(self.q_ref[k], self.v_ref[k], self.a_ref[k])

    def compute(self, t, estimate, ref, g_inv) -> np.ndarray:
        return self.u[self.row]

    def saturated(self, u) -> None:
        pass


class _Identity:
    @staticmethod
    def apply(u):
        return u


def replay(observer, log: RunLog, context) -> tuple[np.ndarray, np.ndarray]:
    """(q-hat, v-hat) of ``observer`` fed the run's measurements and g(y) u of its applied
    commands, tick by tick (``context``: the observer's, for the input gain)."""
    recorded = Recorded(log)
    n = len(log["t"])
    q_hat, v_hat = np.empty_like(recorded.y), np.empty_like(recorded.y)
    tick = Tick(context, observer, recorded, recorded, _Identity(), read=recorded.read, keep=True)
    for k in range(n):
        tick.run(k)
        q_hat[k], v_hat[k] = tick.est.q, tick.est.v
    return q_hat, v_hat


def estimation_bound(log: RunLog, q_hat: np.ndarray, v_hat: np.ndarray, window: float = WINDOW_S) -> float:
    return ultimate_bound(log["t"], estimation_norm(log, q_hat, v_hat), window)
