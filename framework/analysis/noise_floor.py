"""The estimation error that measurement noise alone leaves in an observer: the noise arm
of a high-gain observer's trade-off.

For a high-gain observer of an integrator chain with gains scaled by 1/epsilon (all poles at
-omega, omega = 1/epsilon), Khalil & Praly (2014, "High-gain observers in nonlinear feedback
control", Int. J. Robust Nonlinear Control 24(6), eq. 25) bound the error of the i-th state
by c1 epsilon^(r+1-i) M + c2 mu / epsilon^(i-1): a model-error arm that falls with the
bandwidth and a noise arm that grows with it, for the velocity (i = 2) as mu omega. The
linear observer alone gives c2: ``noise_floor`` runs it on noise of standard deviation mu
with the true state at rest (the observer is linear, so that is its error), and takes the
estimation bound as metrics does (the maximum of the error norm over the last second),
the median over seeds. In a closed loop that does not saturate, the measured bound should
be this floor plus the model-error arm; docs/robustness.md sets the two side by side.
"""

from __future__ import annotations

import numpy as np

from .metrics import WINDOW_S


def noise_floor(observer_factory, context, noise_std: float, duration: float, seeds=range(4)) -> float:
    """Median over ``seeds`` of the estimation bound (all coordinates, positions and
    velocities) of a fresh ``observer_factory()`` fed Gaussian noise of ``noise_std`` on every
    coordinate, the applied input zero, for ``duration`` s at the context's period."""
    n, T = context.n, float(context.period)
    ticks = int(round(duration / T))
    last = ticks - int(round(WINDOW_S / T))
    bounds = []
    for seed in seeds:
        y = np.random.default_rng(seed).normal(0.0, noise_std, (ticks + 1, n))
        observer = observer_factory()
        observer.reset(0.0, y[0])
        gu, worst = np.zeros(n), 0.0
        for k in range(1, ticks + 1):
            est = observer.update(k * T, y[k], gu)
            if k >= last:
                worst = max(worst, float(np.sqrt(est.q @ est.q + est.v @ est.v)))
        bounds.append(worst)
    return float(np.median(bounds))
