"""Observers replayed on a recorded run: every observer sees the same measurements and the
same applied inputs, so their estimation errors compare on one trajectory (as the paper's
Fig. 2 compares the GPI and super-twisting estimates of one closed-loop run)."""

from __future__ import annotations

import numpy as np

from .metrics import WINDOW_S, ultimate_bound
from .runlog import RunLog


def replay(observer, log: RunLog, input_gain) -> tuple[np.ndarray, np.ndarray]:
    """Feed ``observer`` the run's measurements and g(y) u of its applied commands."""
    t, y, u = log["t"], log["y"].copy(), log["u"]
    for k in range(1, len(y)):                    # a held (NaN) sample stays held, as in the loop
        bad = ~np.isfinite(y[k])
        y[k][bad] = y[k - 1][bad]
    q_hat, v_hat = np.empty_like(y), np.empty_like(y)
    est = observer.reset(t[0], y[0])
    q_hat[0], v_hat[0] = est.q, est.v
    for k in range(1, len(t)):
        g, _ = input_gain.at(y[k - 1])
        est = observer.update(t[k], y[k], g @ u[k - 1])
        q_hat[k], v_hat[k] = est.q, est.v
    return q_hat, v_hat


def estimation_bound(log: RunLog, q_hat: np.ndarray, v_hat: np.ndarray, window: float = WINDOW_S) -> float:
    err = np.hstack([log["q_true"] - q_hat, log["v_true"] - v_hat])
    return ultimate_bound(log["t"], np.sqrt(np.sum(err ** 2, axis=1)), window)
