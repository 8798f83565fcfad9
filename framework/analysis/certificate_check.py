"""A certificate against the run it is about (Theorem 1, Lemma 3 vs the nonlinear loop).

On a simulated run, measure the disturbance bound of Assumption 1 (disturbance.py: f0 of
the lumped term over the second half of the run, f1 = 0), certify the run's own GPI and ADRC
gains for it with a tuner's ``certify`` and set the certified ultimate tracking bound beside
the measured one (max ||x - x*|| over the last second, the driven coordinates). Used by
``tune --check`` and by a sweep's ``certify`` key, so that every sample of a study is
checked against its own certificate.
"""

from __future__ import annotations

import numpy as np

from ..core.errors import ConfigError
from ..core.gains import declared_gains
from .disturbance import assumption_bounds, lumped_disturbance


def run_gains(exp) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(H, L, K) of the driven coordinates, as a tuner takes them, from the gains the run's
    observer (H, L of eq. 12) and controller (K of eq. 13) declare."""
    obs, ctl = declared_gains(exp.observer), declared_gains(exp.controller)
    if not {"H", "L"} <= set(obs) or "K" not in ctl:
        raise ConfigError(f"a certificate is for an observer that declares the gains H and L of eq. (12) and a "
                          f"controller that declares K of eq. (13); this run is "
                          f"{exp.names['observer']}+{exp.names['controller']}", "certify")
    act = exp.context.actuated
    return obs["H"][act], obs["L"][act], ctl["K"]


def disturbance_bounds(exp, log) -> dict:
    """Assumption 1's bound as the run meets it: f0 of the driven coordinates' lumped term over
    the run's second half (disturbance.assumption_bounds)."""
    t, rho = lumped_disturbance(log, exp.context.input_gain)
    return assumption_bounds(t, rho[:, exp.context.actuated], since=0.5 * float(log["t"][-1]))


def check(exp, log, tuner, method: str, measured: float, gains=None, bounds=None) -> dict:
    """The measured bound against the certificate of ``tuner`` (named ``method``) for the
    disturbance ``log`` shows (``gains``: (H, L, K) of the driven coordinates; default: the run's own;
    ``bounds``: disturbance_bounds of the run, when the caller has them)."""
    bounds = bounds or disturbance_bounds(exp, log)
    cert = tuner.certify(*(gains or run_gains(exp)), bounds["f0"])
    if cert is None:
        raise ConfigError(f"tuner '{method}' gives no certificate; use riccati or ellipsoid", "certify")
    certified = float(cert["tracking_bound"])
    return {"since_s": bounds["since_s"], "coordinates": [exp.context.nominal.names[i] for i in exp.context.actuated],
            "f0": bounds["f0"].tolist(), "disturbance_center": bounds["center"].tolist(),
            "measured_tracking_bound": measured, "certified_tracking_bound": certified,
            "ratio": measured / certified, "holds": bool(measured <= certified),
            "certified_per_coordinate": [c["tracking_bound"] for c in cert["systems"]]}
