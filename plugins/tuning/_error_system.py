"""The linear error system of eq. (25), z' = Pi(H, L, K) z + D f~, shared by the certificates.

Per coordinate the error z = [Delta (2), delta (p+1), sigma (2)] (eq. 24) obeys

    Delta_q' = Delta_v - h1 Delta_q                          # eq. (20), A - H C^T
    Delta_v' = delta_0 - h2 Delta_q + f~                     # eq. (20), B D^T delta + B f~
    delta_i' = delta_{i+1} - l_i Delta_q,  delta_p' = -l_p Delta_q      # eq. (21)
    sigma_q' = sigma_v + h1 Delta_q                          # eq. (23), H C^T Delta
    sigma_v' = -k_p sigma_q - k_d sigma_v + h2 Delta_q       # eq. (23), A - B K

The modeling error f~ of Assumption 2 enters through B = [0; I] of eq. (20), i.e. only
the velocity row of Delta (Delta_v): the first block row of eq. (25) is B f~, the delta
and sigma rows get nothing (the controller (13) cancels rho0-hat, not f~, and sigma is
driven by the observer error alone). The tracking error is x - x* = Delta + sigma
(x - x-hat + x-hat - x*), so it is E z with E picking Delta_q + sigma_q, Delta_v + sigma_v.

Two forms:
- decoupled: one system per coordinate, N = 2 + (p+1) + 2;
- coupled: the whole robot, N = 4n + n(p+1), stacked state-major as eq. (16) writes it:
  z = [Delta_q (n), Delta_v (n), delta_0 (n) .. delta_p (n), sigma_q (n), sigma_v (n)].
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import scipy.linalg

from biped_adrc.api import DesignError
from biped_adrc.core.extras import require  # beyond the API: the one-line error of an extra of biped-adrc's own

FORMS = ("decoupled", "coupled")


@dataclass(frozen=True)
class ErrorSystem:
    """z' = Pi z + D w (eq. 25) with tracking error x - x* = E z; ``name`` says which
    coordinate (decoupled) or 'coupled'; ``labels`` name the entries of z."""

    name: str
    Pi: np.ndarray        # (N, N), eq. (16)
    D: np.ndarray         # (N, m), the input of f~ (m = 1 decoupled, n coupled)
    E: np.ndarray         # (2 m, N), rows [q - q*, v - v*]
    labels: tuple[str, ...]

    @property
    def N(self) -> int:
        return self.Pi.shape[0]


def coordinate_error_matrix(h, l, k) -> np.ndarray:
    """Pi(H, L, K) of eq. (16) for one coordinate: h = [h1, h2], l = [l0..lp], k = [k_p, k_d]."""
    h, l, k = (np.asarray(a, dtype=float).ravel() for a in (h, l, k))
    Nc = 2 + len(l) + 2
    Pi = np.zeros((Nc, Nc))
    Pi[:Nc - 2, :Nc - 2] = np.eye(Nc - 2, k=1)        # chain: Delta_q -> Delta_v -> delta_0 -> ..
    Pi[:Nc - 2, 0] -= np.concatenate([h, l])          # -H C^T, -L C^T (observer companion form)
    Pi[Nc - 2:, 0] = h                                # H C^T Delta drives sigma (eq. 23)
    Pi[Nc - 2:, Nc - 2:] = [[0.0, 1.0], [-k[0], -k[1]]]   # A - B K
    return Pi


def coordinate_disturbance_input(order: int) -> np.ndarray:
    """(p+5, 1): f~ enters Delta_v only (B f~ in eq. 20/25)."""
    D = np.zeros((order + 5, 1))
    D[1, 0] = 1.0
    return D


def coordinate_tracking_output(order: int) -> np.ndarray:
    """(2, p+5): [q - q*, v - v*] = Delta + sigma."""
    E = np.zeros((2, order + 5))
    E[0, 0] = E[0, order + 3] = 1.0
    E[1, 1] = E[1, order + 4] = 1.0
    return E


def coordinate_labels(order: int) -> tuple[str, ...]:
    return ("Delta_q", "Delta_v", *(f"delta_{i}" for i in range(order + 1)), "sigma_q", "sigma_v")


def state_major(n: int, order: int) -> np.ndarray:
    """Index map: perm[s * n + i] = i * Nc + s, from coordinate-major blocks to the
    state-major stacking of eq. (16). ``M_coupled = M_blocks[perm][:, perm]``."""
    Nc = order + 5
    return np.array([i * Nc + s for s in range(Nc) for i in range(n)])


def _checked(H, L, K) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    H, L, K = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (H, L, K))
    n = H.shape[0]
    if H.shape != (n, 2) or K.shape != (n, 2) or L.shape[0] != n or L.shape[1] < 1:
        raise DesignError(f"gains need H (n, 2), L (n, p+1), K (n, 2); got {H.shape}, {L.shape}, {K.shape}")
    return H, L, K


def error_systems(H, L, K, form: str = "decoupled", names=None) -> list[ErrorSystem]:
    """The error system(s) of eq. (25) for per-coordinate gains (rows of H, L, K):
    n systems of size p+5 (decoupled) or one of size 4n + n(p+1) (coupled)."""
    H, L, K = _checked(H, L, K)
    n, order = H.shape[0], L.shape[1] - 1
    names = list(names) if names is not None else [f"q{i}" for i in range(n)]
    if form not in FORMS:
        raise DesignError(f"form {form!r} is not allowed; allowed: {', '.join(map(repr, FORMS))}")
    D1, E1, lab1 = coordinate_disturbance_input(order), coordinate_tracking_output(order), coordinate_labels(order)
    Pis = [coordinate_error_matrix(H[i], L[i], K[i]) for i in range(n)]
    if form == "decoupled":
        return [ErrorSystem(names[i], Pis[i], D1.copy(), E1.copy(), lab1) for i in range(n)]
    perm = state_major(n, order)
    Pi = scipy.linalg.block_diag(*Pis)[perm][:, perm]
    D = scipy.linalg.block_diag(*[D1] * n)[perm]                    # column i: row (1 * n + i), Delta_v of coordinate i
    E_blocks = scipy.linalg.block_diag(*[E1] * n)                   # rows (i, q), (i, v) -> reorder to [q (n); v (n)]
    rows = np.array([2 * i + j for j in range(2) for i in range(n)])
    E = E_blocks[rows][:, perm]
    labels = tuple(f"{lab1[s]}[{names[i]}]" for s in range(order + 5) for i in range(n))
    return [ErrorSystem("coupled", Pi, D, E, labels)]


def balancing(Pi: np.ndarray) -> np.ndarray:
    """Diagonal scaling t of z = diag(t) z_b that balances Pi (the error states span many
    orders of magnitude: delta_p ~ w_o^(p+2) Delta_q); both certificates work in z_b."""
    _, (t, _) = scipy.linalg.matrix_balance(Pi, permute=False, separate=True)
    return t


@dataclass(frozen=True)
class BoundParams:
    """What both certificates take: the gains being certified (Ackermann, eq. 15) and the
    disturbance class of Assumption 1, ||f~||^2 <= f0 + f1 ||x||^2."""

    order: int = field(default=2, metadata={"help": "GPI extension order p (p + 1 extended states)"})
    observer_bandwidth: float = field(default=40.0, metadata={
        "help": "Ackermann observer poles at -w_o (the gains being certified)", "unit": "rad/s"})
    controller_bandwidth: float = field(default=20.0, metadata={
        "help": "Ackermann controller poles at -w_c (the gains being certified)", "unit": "rad/s"})
    f0: float = field(default=1.0, metadata={
        "help": "||f~||^2 <= f0 + f1 ||x||^2: constant part (per coordinate when decoupled)", "unit": "(rad/s^2)^2"})
    f1: float = field(default=0.0, metadata={
        "help": "||f~||^2 <= f0 + f1 ||x||^2: state-proportional part", "unit": "1/s^4"})
    x_star_max: float = field(default=1.0, metadata={
        "help": "bound on ||x*|| of the reference state (per coordinate when decoupled)"})
    split: float = field(default=1.0, metadata={
        "help": "Young weight s in ||x||^2 <= (1+s)||x*||^2 + (1+1/s)||x - x*||^2"})

    def validate(self) -> None:
        if isinstance(self.order, bool) or not isinstance(self.order, int) or not 0 <= self.order <= 6:
            raise ValueError(f"key 'order' must be an integer from 0 to 6, got {self.order!r}")
        form = getattr(self, "form", FORMS[0])
        if form not in FORMS:
            raise ValueError(f"key 'form' = {form!r} is not allowed; allowed: {', '.join(map(repr, FORMS))}")
        for key in ("observer_bandwidth", "controller_bandwidth", "f0", "split"):
            if not getattr(self, key) > 0:
                raise ValueError(f"key '{key}' must be positive, got {getattr(self, key)}")
        for key in ("f1", "x_star_max"):
            if not getattr(self, key) >= 0:
                raise ValueError(f"key '{key}' must be >= 0, got {getattr(self, key)}")


def certify_each(certify, H, L, K, f0, params, names) -> dict:
    """``certify`` (a tuner's) one coordinate at a time, each with its own bound f0[i] and
    f1 = 0: the decoupled certificate of a measured disturbance (tune --check)."""
    H, L, K = _checked(H, L, K)
    names = list(names)
    certs = []
    for i in range(H.shape[0]):
        one = replace(params, f0=max(float(f0[i]), 1e-12), f1=0.0, form="decoupled")
        certs.extend(certify(H[i:i + 1], L[i:i + 1], K[i:i + 1], one, [names[i]])["systems"])
    return {"form": "decoupled", "systems": certs,
            "tracking_bound": float(np.sqrt(sum(c["tracking_bound"] ** 2 for c in certs)))}


SDP_OK = ("optimal", "optimal_inaccurate")


def solve_at_multiplier(sdp, alpha: float) -> str:
    """Set the multiplier parameters of a Lemma 3 SDP (ellipsoid.py, _synthesis.py: attributes
    alpha, alpha_c0, inv_alpha_c1 when c1 > 0, problem, solver) and solve it. The solver's
    status, or 'solver error (...)'; a solution counts when the status is in SDP_OK."""
    import warnings

    cp = require("cvxpy", "the invariant-ellipsoid LMIs (tune --method ellipsoid)")
    sdp.alpha.value = alpha
    sdp.alpha_c0.value = alpha / sdp.c0
    if sdp.c1 > 0:
        sdp.inv_alpha_c1.value = sdp.c0 / (alpha * sdp.c1)
    try:
        with warnings.catch_warnings():    # 'optimal_inaccurate' is reported in the status
            warnings.filterwarnings("ignore", message="Solution may be inaccurate")
            sdp.problem.solve(solver=sdp.solver)
    except cp.error.SolverError as exc:
        return f"solver error ({exc})".splitlines()[0]
    return sdp.problem.status


def golden_section(cost, lo: float, hi: float, iterations: int) -> None:
    """Golden-section search for the minimum of ``cost`` on [lo, hi]. Both tuners use it
    for their scalar multiplier (on a log scale, after a coarse grid) and keep every value
    they computed, so nothing is returned."""
    g = (np.sqrt(5.0) - 1.0) / 2.0
    a, b = hi - g * (hi - lo), lo + g * (hi - lo)
    fa, fb = cost(a), cost(b)
    for _ in range(iterations):
        if fa < fb:
            hi, b, fb = b, a, fa
            a = hi - g * (hi - lo)
            fa = cost(a)
        else:
            lo, a, fa = a, b, fb
            b = lo + g * (hi - lo)
            fb = cost(b)
