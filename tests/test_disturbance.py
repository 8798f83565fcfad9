"""The lumped disturbance measured on the truth (biped_adrc.analysis.disturbance) against the GPI
observer's own estimate of it (eq. 12): two independent computations of rho."""

import numpy as np

from biped_adrc.analysis.disturbance import assumption_bounds, lumped_disturbance
from biped_adrc.core import loop
from biped_adrc.run.scenario import Scenario, build


def test_measured_disturbance_matches_the_gpi_estimate():
    exp = build(Scenario.load(None, {"duration": 2.0}))
    log = loop.run(exp)
    t, rho = lumped_disturbance(log, exp.context.input_gain)
    late = t >= 1.0
    # rho_k is the mean over [t_k, t_k+1]; the observer has seen that interval at t_k+1
    est = log["rho_hat"][1:][late]
    rms = lambda e: np.sqrt(np.mean(e ** 2, axis=0))
    assert np.all(rms(rho[late] - est) < 0.2 * rms(rho[late]))    # the observer tracks it ...
    assert np.all(np.abs(rho[late]).max(axis=0) > 0.1)            # ... and there is something to track
    b = assumption_bounds(t, rho, since=1.0)
    f = rho[late] - b["center"]
    assert np.allclose(np.abs(f).max(axis=0) ** 2, b["f0"])
    assert np.all(b["f0"] <= b["max_abs_rho"] ** 2 + 1e-12)
