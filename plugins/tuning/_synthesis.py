"""The controller gain K of eq. (13) synthesised inside the invariant-ellipsoid LMI of Lemma 3.

For one coordinate the error system (25) is block lower triangular: the observer error
z_o = [Delta, delta] runs on its own (eqs. 20-21) and drives the tracking error of the
estimate, sigma' = (A - B K) sigma + H C^T Delta (eq. 23). With the observer gains fixed,
Pi X is linear in (X, K X) only if X keeps that split, X = diag(X_o, X_s); then the usual
change of variables Y = K X_s makes (A - B K) X_s = A X_s - B Y linear, and Lemma 3's LMI
(ellipsoid.py) becomes an LMI in (X_o, X_s, Y):

    [[Pi_oo X_o + X_o Pi_oo^T + a X_o,   X_o Pi_so^T,                     D_o,    X_o E_o^T],
     [Pi_so X_o,              A X_s - B Y + (.)^T + a X_s,                0,      X_s E_s^T],
     [D_o^T,                  0,                            -(a / c0) I,          0        ],
     [E_o X_o,                E_s X_s,                       0,      -(c0 / (a c1)) I     ]] <= 0

(the last row and column only when c1 > 0), with K = Y X_s^-1. Without a limit the optimum
is K -> infinity (sigma is then driven by the observer error alone), which a 5-ms sampled
loop with saturated actuators cannot follow, so the poles of A - B K are kept in the disk
|s| <= r (the LMI region [[-r X_s, A X_s - B Y], [(.)^T, -r X_s]] < 0, same X_s: conservative).
The block-diagonal X is a restriction, and a tight one here: it drops the correlation of
Delta and sigma (the estimate's tracking error mirrors the observer error, x - x* = Delta +
sigma is much smaller than either), so the gains it finds are not always better than
Ackermann's once certified with a full X. ``refine_controller`` therefore goes on from the
better of the two (and of a coarse grid) with a derivative-free local search of (k_p, k_d)
on the full-X certificate, within the gains of a double pole at -r (k_p <= r^2, k_d <= 2 r);
it keeps its starting point unless it finds a smaller certified bound.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.optimize

from biped_adrc.api import DesignError
from biped_adrc.core.extras import require  # beyond the API: the one-line error of an extra of biped-adrc's own

from ._error_system import SDP_OK, ErrorSystem, balancing, solve_at_multiplier


class ControllerSynthesisSDP:
    """The LMI above for one coordinate's error system, alpha a cvxpy Parameter."""

    def __init__(self, system: ErrorSystem, c0: float, c1: float, radius: float, solver: str):
        cp = require("cvxpy", "the invariant-ellipsoid LMIs (tune --method ellipsoid)")
        self.c0, self.c1, self.solver = c0, c1, solver
        Pi, D, E = system.Pi, system.D, system.E
        N = system.N
        o, s = slice(0, N - 2), slice(N - 2, N)
        # Balance with the given design's Pi (its K is only a starting scale, not kept).
        t = balancing(Pi)
        self.t_s = t[s]
        Pi_b, D_b, E_b = Pi * np.outer(1.0 / t, t), D / t[:, None], E * t[None, :]
        A = np.array([[0.0, 1.0], [0.0, 0.0]]) * np.outer(1.0 / t[s], t[s])
        B = np.array([[0.0], [1.0]]) / t[s][:, None]
        No, m, k = N - 2, D.shape[1], E.shape[0]
        self.Xo = cp.Variable((No, No), symmetric=True)
        self.Xs = cp.Variable((2, 2), symmetric=True)
        self.Y = cp.Variable((1, 2))
        self.alpha = cp.Parameter(nonneg=True)
        self.alpha_c0 = cp.Parameter(nonneg=True)
        Xo, Xs, Y, a = self.Xo, self.Xs, self.Y, self.alpha
        AXs = A @ Xs - B @ Y
        top = cp.bmat([[Pi_b[o, o] @ Xo + Xo @ Pi_b[o, o].T + a * Xo, Xo @ Pi_b[s, o].T],
                       [Pi_b[s, o] @ Xo, AXs + AXs.T + a * Xs]])
        Dz = D_b
        rows = [[top, Dz], [Dz.T, -self.alpha_c0 * np.eye(m)]]
        if c1 > 0:
            self.inv_alpha_c1 = cp.Parameter(nonneg=True)
            EX = cp.hstack([E_b[:, o] @ Xo, E_b[:, s] @ Xs])
            rows = [[top, Dz, EX.T], [Dz.T, -self.alpha_c0 * np.eye(m), np.zeros((m, k))],
                    [EX, np.zeros((k, m)), -self.inv_alpha_c1 * np.eye(k)]]
        lmi = cp.bmat(rows)
        lmi = 0.5 * (lmi + lmi.T)
        disk = cp.bmat([[-radius * Xs, AXs], [AXs.T, -radius * Xs]])
        disk = 0.5 * (disk + disk.T)
        eps = 1e-9
        objective = cp.trace(E_b[:, o] @ Xo @ E_b[:, o].T) + cp.trace(E_b[:, s] @ Xs @ E_b[:, s].T)
        self.problem = cp.Problem(cp.Minimize(objective), [
            lmi << -eps * np.eye(lmi.shape[0]), disk << -eps * np.eye(4),
            Xo >> eps * np.eye(No), Xs >> eps * np.eye(2)])

    def solve(self, alpha: float):
        status = solve_at_multiplier(self, alpha)
        if status not in SDP_OK or self.Y.value is None:
            return np.inf, status, None
        K_b = self.Y.value @ np.linalg.inv(self.Xs.value)
        return float(self.problem.value), self.problem.status, (K_b / self.t_s[None, :]).ravel()


def synthesize_controller(system: ErrorSystem, c0: float, c1: float, radius: float, solver: str,
                          alpha_search) -> dict:
    """K = [k_p, k_d] for one coordinate from the LMI of the module docstring, alpha by
    ``alpha_search`` over (0, 2 x the observer block's decay rate)."""
    if not radius > 0:
        raise DesignError(f"controller pole radius must be positive, got {radius}")
    obs = system.Pi[:-2, :-2]
    decay = -float(np.max(np.linalg.eigvals(obs).real))
    if not decay > 0:
        raise DesignError(f"the observer error dynamics (eqs. 20-21) of '{system.name}' are not Hurwitz")
    start = time.perf_counter()
    sdp = ControllerSynthesisSDP(system, c0, c1, radius, solver)
    (alpha, value, status, K), solves = alpha_search(sdp.solve, 2.0 * min(decay, radius),
                                                     f"'{system.name}' with K synthesised", solver)
    closed = np.linalg.eigvals(np.array([[0.0, 1.0], [-K[0], -K[1]]]))
    return {"K": K.tolist(), "alpha": alpha, "objective": value, "status": status, "solves": solves,
            "pole_radius": radius, "controller_poles": [complex(e) for e in closed],
            "solve_time": time.perf_counter() - start}


def refine_controller(bound_of, start: np.ndarray, radius: float, grid: int = 6, evaluations: int = 60) -> dict:
    """Nelder-Mead on (log k_p, log k_d) of ``bound_of(K) -> certified tracking bound`` (full-X
    Lemma 3) within 1 <= k_p <= r^2, 1 <= k_d <= 2 r, from the best of ``start`` and a
    grid x grid log grid of the box (the bound is not convex in K). Every point is a
    certified design; the best one is returned with its bound."""
    seen: dict[tuple, float] = {}

    def cost(x):
        K = np.exp(x)
        key = tuple(np.round(x, 12))
        if key not in seen:
            try:
                seen[key] = bound_of(K)
            except DesignError:
                seen[key] = np.inf
        return seen[key]

    box = [(0.0, np.log(radius ** 2)), (0.0, np.log(2.0 * radius))]
    x0 = np.clip(np.log(np.maximum(start, 1.0)), [b[0] for b in box], [b[1] for b in box])
    start_bound = cost(x0)
    for x in np.stack(np.meshgrid(*[np.linspace(lo, hi, grid) for lo, hi in box]), -1).reshape(-1, 2):
        cost(x)
    lo, hi = np.array([b[0] for b in box]), np.array([b[1] for b in box])
    best = np.clip(np.array(min(seen, key=seen.get)), lo, hi)
    res = scipy.optimize.minimize(cost, best, method="Nelder-Mead", bounds=box,
                                  options={"xatol": 1e-2, "fatol": 1e-6, "maxfev": evaluations})
    best = min(seen, key=seen.get)
    return {"K": np.exp(np.array(best)).tolist(), "tracking_bound": seen[best], "start": np.exp(x0).tolist(),
            "start_bound": start_bound, "evaluations": len(seen), "converged": bool(res.success)}
