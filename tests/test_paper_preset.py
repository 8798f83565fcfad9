"""The paper's printed gains (section 8) under the documented interpretation (docs/paper-gains.md)."""

import numpy as np

from biped_adrc.analysis import metrics
from biped_adrc.core import loop
from biped_adrc.plugins.controllers.adrc import ADRCParams, controller_gain_matrix
from biped_adrc.plugins.observers.gpi import PAPER_H, PAPER_L, GPIParams, error_matrix, gain_matrix
from biped_adrc.run.scenario import Scenario, build


def coupled_error_matrix(obs_gains: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Pi(H, L, K) of eq. (16) for one coordinate, z = [Delta (2), delta (p+1), sigma (2)]."""
    A_o = error_matrix(obs_gains)                 # [[A - H C^T, B D^T], [-L C^T, Phi]]
    N = A_o.shape[0]
    Pi = np.zeros((N + 2, N + 2))
    Pi[:N, :N] = A_o
    Pi[N:, 0] = obs_gains[:2]                     # H C^T Delta drives sigma (eq. 23)
    Pi[N:, N:] = [[0.0, 1.0], [-k[0], -k[1]]]     # A - B K
    return Pi


def test_paper_gains_give_hurwitz_coupled_error_dynamics():
    obs = gain_matrix(GPIParams(preset="paper"), 7)
    K = controller_gain_matrix(ADRCParams(preset="paper"), 7)
    for i in range(7):
        eig = np.linalg.eigvals(coupled_error_matrix(obs[i], K[i]))
        assert np.max(eig.real) < 0
        expected = sorted([-PAPER_H[i]] * 2 + [-PAPER_L[i]] * 3 + [-np.sqrt(K[i, 0])] * 2)
        assert np.allclose(sorted(eig.real), expected, rtol=1e-3)


# The paper's own baseline: its super-twisting differentiator and a PID tuned for it.
PAPER_BASELINE = {"observers.st.variant": "differentiator", "observers.st.lipschitz": 1000.0,
                  "controllers.pid.bandwidth": 3.0}


def test_paper_preset_runs_and_keeps_the_ordering_against_pid():
    """The paper's gains against the paper's ST+PID: 0.22 against 9.0 over 2 s (measured);
    against the re-tuned PID on the ST observer (0.32) they stay ahead, by less."""
    for baseline, margin in ((PAPER_BASELINE, 3.0), ({}, 1.0)):
        sc = Scenario.load(None, {"duration": 2.0, "observer.preset": "paper", "controller.preset": "paper", **baseline})
        r_gpi = metrics.summarize(loop.run(build(sc)))
        r_pid = metrics.summarize(loop.run(build(sc, observer="st", controller="pid")))
        assert r_gpi["status"] == "completed"
        assert margin * r_gpi["tracking_bound"] < r_pid["tracking_bound"], baseline
