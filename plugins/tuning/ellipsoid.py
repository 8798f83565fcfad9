"""Lemma 3 (eqs. 37-41) as a semidefinite program: the smallest invariant ellipsoid
{z : z^T P z <= 1} of the error system (25), z' = Pi z + D w, for disturbances with
||w||^2 <= c0 + c1 ||E z||^2, c0 = f0 + f1 (1 + s) x*_max^2, c1 = f1 (1 + 1/s)
(the bound of Theorem 1 with x = x* + E z, docs/certificates.md).

S-procedure: V = z^T P z, V' <= 0 whenever V >= 1 and the bound holds, if for some alpha > 0

    [[P Pi + Pi^T P + alpha P + (alpha c1 / c0) E^T E,  P D],
     [D^T P,                                   -(alpha / c0) I]] <= 0,

which also gives V' <= -alpha (V - 1), so V(t) - 1 <= (V(0) - 1) e^(-alpha t). With
X = P^-1 (congruence by diag(X, I), Schur complement on the c1 term) it is linear in X:

    [[Pi X + X Pi^T + alpha X,   D,                 X E^T            ],
     [D^T,                      -(alpha / c0) I,    0                ],
     [E X,                       0,                -(c0 / (alpha c1)) I]] <= 0.

Objective: tr(E X E^T) -> min, the sum of the squared semi-axes of the ellipsoid's
projection onto the tracking error x - x* = E z. (The paper's tr P -> max also shrinks the
directions of the observer's extended states, which do not matter for tracking, and is
not linear in the projection.) alpha is searched in (0, 2 |max Re eig Pi|).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from biped_adrc.api import Design, DesignError, Tuner, check_hurwitz
from biped_adrc.core.extras import require  # beyond the API: the one-line error of an extra of biped-adrc's own

from ._error_system import (SDP_OK, BoundParams, ErrorSystem, balancing, certify_each, error_systems, golden_section,
                            solve_at_multiplier, state_major)
from ._synthesis import refine_controller, synthesize_controller
from .riccati import ackermann_gains

SOLVERS = ("CLARABEL", "SCS")


class _EllipsoidSDP:
    """The LMI in X for one error system, with alpha as cvxpy Parameters (compiled once)."""

    def __init__(self, system: ErrorSystem, c0: float, c1: float, solver: str):
        cp = require("cvxpy", "the invariant-ellipsoid LMIs (tune --method ellipsoid)")
        self.system, self.c0, self.c1, self.solver = system, c0, c1, solver
        N, m, Pi, D, E = system.N, system.D.shape[1], system.Pi, system.D, system.E
        # Work in balanced coordinates z = T z_b (states span orders of magnitude).
        t = balancing(Pi)
        self.t = t
        Pi_b, D_b, E_b = Pi * np.outer(1.0 / t, t), D / t[:, None], E * t[None, :]
        self.X = cp.Variable((N, N), symmetric=True)
        self.alpha = cp.Parameter(nonneg=True)
        self.alpha_c0 = cp.Parameter(nonneg=True)         # alpha / c0
        X = self.X
        top = Pi_b @ X + X @ Pi_b.T + self.alpha * X
        blocks = [[top, D_b], [D_b.T, -self.alpha_c0 * np.eye(m)]]
        if c1 > 0:
            self.inv_alpha_c1 = cp.Parameter(nonneg=True)  # c0 / (alpha c1)
            k = E_b.shape[0]
            blocks = [[top, D_b, X @ E_b.T],
                      [D_b.T, -self.alpha_c0 * np.eye(m), np.zeros((m, k))],
                      [E_b @ X, np.zeros((k, m)), -self.inv_alpha_c1 * np.eye(k)]]
        lmi = cp.bmat(blocks)
        size = lmi.shape[0]
        lmi = 0.5 * (lmi + lmi.T)
        eps = 1e-9
        self.problem = cp.Problem(cp.Minimize(cp.trace(E_b @ X @ E_b.T)),
                                  [lmi << -eps * np.eye(size), X >> eps * np.eye(N)])

    def solve(self, alpha: float):
        status = solve_at_multiplier(self, alpha)
        if status not in SDP_OK or self.X.value is None:
            return np.inf, status, None
        X = self.X.value * np.outer(self.t, self.t)          # back to physical coordinates
        return float(np.trace(self.system.E @ X @ self.system.E.T)), status, 0.5 * (X + X.T)


def alpha_search(solve, a_max: float, what: str, solver: str, grid: int = 12, refine: int = 12):
    """The multiplier alpha of Lemma 3 by a log grid on (0, a_max) and golden-section
    refinement. ``solve(alpha) -> (objective, status, solution)``; returns the best
    (alpha, objective, status, solution) and the number of solves."""
    tried: dict[float, tuple] = {}

    def cost(log_a):
        a = float(np.exp(log_a))
        if a not in tried:
            tried[a] = solve(a)
        return tried[a][0]

    logs = np.log(a_max) + np.linspace(np.log(1e-4), np.log(0.999), grid)
    values = [cost(g) for g in logs]
    i = int(np.argmin(values))
    if not np.isfinite(values[i]):
        statuses = sorted({v[1] for v in tried.values()})
        best_a = float(np.exp(logs[len(logs) // 2]))
        raise DesignError(f"invariant-ellipsoid LMI of {what} is infeasible for every multiplier alpha tried in "
                          f"({np.exp(logs[0]):.3g}, {np.exp(logs[-1]):.3g}) (solver {solver}: {', '.join(statuses)}; "
                          f"e.g. alpha = {best_a:.3g}); lower f1 or x_star_max")
    golden_section(cost, logs[max(i - 1, 0)], logs[min(i + 1, len(logs) - 1)], refine)
    best = min(tried, key=lambda k: tried[k][0])
    return (best, *tried[best]), len(tried)


def _decay_limit(Pi: np.ndarray, what: str) -> tuple[np.ndarray, float]:
    """Hurwitz check of Pi and the multiplier range (0, 2 |max Re eig Pi|) of the line search."""
    eig = check_hurwitz(Pi, f"Pi(H, L, K) of eq. (16) for {what}")
    return eig, 2.0 * float(-np.max(eig.real))


def _ellipsoid_report(system: ErrorSystem, X: np.ndarray, eig, **solve_info) -> dict:
    """The certificate of one error system from X = P^-1: P, the tracking-error projection
    E X E^T (its semi-axes and directions) and the bounds."""
    P = np.linalg.inv(X)
    P = 0.5 * (P + P.T)
    track = system.E @ X @ system.E.T
    m = track.shape[0] // 2
    axes, directions = np.linalg.eigh(track)
    return {
        "name": system.name, "N": system.N, **solve_info, "P": P.tolist(), "X": X.tolist(),
        "tracking_semi_axes": np.sqrt(np.clip(axes, 0.0, None)).tolist(),
        "tracking_axes_directions": directions.tolist(),
        "tracking_bound": float(np.sqrt(max(axes[-1], 0.0))),
        "position_bounds": np.sqrt(np.clip(np.diag(track)[:m], 0.0, None)).tolist(),
        "velocity_bounds": np.sqrt(np.clip(np.diag(track)[m:], 0.0, None)).tolist(),
        "Pi_eigenvalues": [complex(e) for e in eig], "labels": list(system.labels),
    }


def invariant_ellipsoid(system: ErrorSystem, c0: float, c1: float = 0.0, solver: str = "CLARABEL",
                        grid: int = 12, refine: int = 12) -> dict:
    """Lemma 3: the smallest (tr E X E^T) invariant ellipsoid of one error system, with the
    multiplier alpha found by a log grid and golden-section refinement."""
    what = f"'{system.name}'"
    eig, a_max = _decay_limit(system.Pi, what)
    start = time.perf_counter()
    sdp = _EllipsoidSDP(system, c0, c1, solver)
    (alpha, value, status, X), solves = alpha_search(sdp.solve, a_max, what, solver, grid, refine)
    return _ellipsoid_report(system, X, eig, alpha=alpha, alpha_range=[0.0, a_max], objective=value,
                             solver=solver, status=status, solve_time=time.perf_counter() - start,
                             solves=solves, c0=c0, c1=c1)


def coupled_invariant_ellipsoid(blocks: list[ErrorSystem], coupled: ErrorSystem, c0: float, c1: float = 0.0,
                                solver: str = "CLARABEL") -> dict:
    """Lemma 3 for the whole robot (N = 4n + n(p+1)), solved through its block structure.

    The coupled error system is the coordinates' systems stacked (Pi, D, E block diagonal up
    to the state-major permutation), with one disturbance bound ||w||^2 <= c0 + c1 ||E z||^2
    and one multiplier alpha. Flipping the sign of one coordinate's error states maps the
    SDP to itself, so (the SDP being convex) averaging an optimal X over these flips gives
    an optimal X that is block diagonal; with X block diagonal the LMI splits into one LMI
    a coordinate -- the decoupled LMI with the coupled c0, c1 and a shared alpha. So the
    coupled optimum is n SDPs of size p + 5 a multiplier instead of one of size 4n + n(p+1);
    the same optimum (tests/test_tuning.py compares it with the dense SDP).
    """
    start = time.perf_counter()
    limits = [_decay_limit(b.Pi, f"'{b.name}'") for b in blocks]
    a_max = min(limit for _, limit in limits)
    sdps = [_EllipsoidSDP(b, c0, c1, solver) for b in blocks]

    def solve(alpha):
        parts = [sdp.solve(alpha) for sdp in sdps]
        if not all(np.isfinite(v) for v, _, _ in parts):
            return np.inf, next(st for v, st, _ in parts if not np.isfinite(v)), None
        return sum(v for v, _, _ in parts), ", ".join(sorted({st for _, st, _ in parts})), [X for _, _, X in parts]

    (alpha, value, status, Xs), solves = alpha_search(solve, a_max, "the coupled system", solver)
    n, Nc = len(blocks), blocks[0].N
    perm = state_major(n, Nc - 5)
    X = scipy.linalg.block_diag(*Xs)[perm][:, perm]
    eig = np.concatenate([e for e, _ in limits])
    return _ellipsoid_report(coupled, X, eig, alpha=alpha, alpha_range=[0.0, a_max], objective=value,
                             solver=solver, status=status, solve_time=time.perf_counter() - start,
                             solves=solves * n, c0=c0, c1=c1, structure="blocks")


@dataclass(frozen=True)
class EllipsoidParams(BoundParams):
    form: str = field(default="decoupled", metadata={
        "help": "'decoupled': one SDP per coordinate (N = p+5); 'coupled': one for the robot (N = 4n + n(p+1))"})
    solver: str = field(default="CLARABEL", metadata={"help": "cvxpy SDP solver: 'CLARABEL' or 'SCS'"})
    synthesize: bool = field(default=False, metadata={
        "help": "synthesise the controller gain K inside the LMI (Y = K X_s) instead of Ackermann's"})
    pole_radius: float = field(default=0.0, metadata={
        "help": "with synthesize: the poles of A - B K stay in |s| <= pole_radius (LMI) and the gains within "
                "a double pole's there (refinement); 0 = observer_bandwidth (the controller no faster than the observer)",
        "unit": "rad/s"})

    def validate(self) -> None:
        super().validate()
        if not self.pole_radius >= 0:
            raise ValueError(f"key 'pole_radius' must be >= 0, got {self.pole_radius}")
        if self.solver not in SOLVERS:
            raise ValueError(f"key 'solver' = {self.solver!r} is not allowed; allowed: {', '.join(map(repr, SOLVERS))}")


def disturbance_bound(f0: float, f1: float, x_star_max: float, split: float) -> tuple[float, float]:
    """(c0, c1) of ||f~||^2 <= c0 + c1 ||x - x*||^2, from f0 + f1 ||x||^2 by Young's inequality."""
    return f0 + f1 * (1.0 + split) * x_star_max ** 2, f1 * (1.0 + 1.0 / split)


def certify(H, L, K, params: EllipsoidParams, names=None, progress=None) -> dict:
    """Lemma 3 certificates for given per-coordinate gains."""
    c0, c1 = disturbance_bound(params.f0, params.f1, params.x_star_max, params.split)
    blocks = error_systems(H, L, K, "decoupled", names)
    if params.form == "coupled":
        certs = [coupled_invariant_ellipsoid(blocks, error_systems(H, L, K, "coupled", names)[0], c0, c1, params.solver)]
    else:
        certs = []
        for i, s in enumerate(blocks):
            certs.append(invariant_ellipsoid(s, c0, c1, params.solver))
            if progress is not None:
                progress((i + 1) / len(blocks))
    return {"form": params.form, "systems": certs,
            "tracking_bound": float(np.sqrt(sum(c["tracking_bound"] ** 2 for c in certs))),
            "solve_time": float(sum(c["solve_time"] for c in certs))}


def synthesized_gains(H, L, K, params: EllipsoidParams, names=None, progress=None) -> tuple[np.ndarray, list[dict]]:
    """K of every coordinate synthesised in the LMI (_synthesis.py) and refined on the full
    certificate, the observer gains kept. Coordinates with the same error system share one
    design (identical problems)."""
    c0, c1 = disturbance_bound(params.f0, params.f1, params.x_star_max, params.split)
    radius = params.pole_radius or params.observer_bandwidth
    H, L, K = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (H, L, K))
    done: dict[bytes, dict] = {}
    found = []
    for i, system in enumerate(error_systems(H, L, K, "decoupled", names)):
        key = np.r_[H[i], L[i], K[i]].tobytes()
        if key not in done:
            bound_of = lambda k, i=i: invariant_ellipsoid(
                error_systems(H[i:i + 1], L[i:i + 1], np.atleast_2d(k))[0], c0, c1, params.solver,
                grid=8, refine=8)["tracking_bound"]
            start = time.perf_counter()
            lmi = synthesize_controller(system, c0, c1, radius, params.solver, alpha_search)
            ackermann_bound, lmi_bound = bound_of(K[i]), bound_of(np.array(lmi["K"]))
            seed = K[i] if ackermann_bound <= lmi_bound else np.array(lmi["K"])
            refined = refine_controller(bound_of, seed, radius)
            done[key] = {"K": refined["K"], "ackermann_K": K[i].tolist(), "ackermann_bound": ackermann_bound,
                         "lmi": lmi, "lmi_bound": lmi_bound, "refined": refined,
                         "solve_time": time.perf_counter() - start}
        found.append({"name": system.name, **done[key]})
        if progress is not None:
            progress((i + 1) / H.shape[0])
    return np.array([f["K"] for f in found]), found


class EllipsoidTuner(Tuner):
    """Ackermann gains (eq. 15) with the invariant-ellipsoid certificate of Lemma 3, or
    (synthesize = true) the controller gain K synthesised inside the LMI and then certified."""

    Params = EllipsoidParams

    def design(self) -> Design:
        p = self.params
        names = self.context.nominal.names
        H, L, K = ackermann_gains(p.order, p.observer_bandwidth, p.controller_bandwidth, self.context.n)
        synthesis = None
        if p.synthesize:
            K, synthesis = synthesized_gains(H, L, K, p, names, lambda f: self.progress(0.8 * f))
        start = 0.8 if p.synthesize else 0.0
        cert = certify(H, L, K, p, names, lambda f: self.progress(start + (1.0 - start) * f))
        if synthesis is not None:
            cert["synthesis"] = synthesis
            cert["solve_time"] += float(sum({id(s["lmi"]): s["solve_time"] for s in synthesis}.values()))
        return Design("ellipsoid", H, L, K, cert)

    def certify(self, H, L, K, f0) -> dict:
        return certify_each(certify, H, L, K, f0, self.params, self.context.nominal.names)
