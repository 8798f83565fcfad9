"""The disturbance of a run in the sense of Assumptions 1-2, measured on the simulated truth.

Along a run, the lumped term of eq. (5) is rho(t) = q''(t) - g(q) u(t): everything the
nominal input gain does not explain (drift f(x), contact forces, model error xi). Assumption 2
splits it as rho = a^T kappa + f~ with a^T kappa the chain of integrators of eq. (11); the
certificates of Theorem 1 and Lemma 3 then need a bound on f~ alone. A constant a_0 is the
one polynomial that stays bounded for all t, so the split used here is rho = c + f~ with c
the mid-range of rho over the window: the smallest max |f~| any constant gives. Then
f0_i = max |f~_i|^2 over the window (f1 = 0) is the bound of Assumption 1 that this run meets.

q'' is the mean acceleration over each hold interval, (v_{k+1} - v_k) / T, the quantity the
zero-order-held input acts on.
"""

from __future__ import annotations

import numpy as np

from ..core.errors import UserError


def lumped_disturbance(log, input_gain) -> tuple[np.ndarray, np.ndarray]:
    """(t_k, rho_k) for k = 0 .. N-2 from the log's true velocities and applied inputs."""
    t, v, u, y = log["t"], log["v_true"], log["u"], log["y"]
    if len(t) < 3 or np.isnan(v).all():
        raise UserError("the disturbance needs the simulated truth (v_true) of at least three ticks; "
                        "hardware runs have none")
    T = np.diff(t)
    acc = np.diff(v, axis=0) / T[:, None]
    gu = np.array([input_gain.at(y[k])[0] @ u[k] for k in range(len(t) - 1)])
    return t[:-1], acc - gu


def assumption_bounds(t: np.ndarray, rho: np.ndarray, since: float) -> dict:
    """Per coordinate: the constant c_i, f0_i = max |rho_i - c_i|^2 over t >= since."""
    sel = t >= since
    if not sel.any():
        raise UserError(f"no samples after t = {since:.3g} s to measure the disturbance on")
    window = rho[sel]
    hi, lo = window.max(axis=0), window.min(axis=0)
    center = 0.5 * (hi + lo)
    return {"since_s": float(since), "center": center, "f0": (0.5 * (hi - lo)) ** 2,
            "max_abs_rho": np.abs(window).max(axis=0)}
