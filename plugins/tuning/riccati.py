"""Theorem 1 as a certificate: the Riccati equation (18) for the error system (25) and the
ultimate bound it gives on V = z^T P z and on the tracking error x - x*.

Derivation (docs/certificates.md): with ||f~||^2 <= f0 + f1 ||x||^2, Young's inequality
2 z^T P D f~ <= lambda z^T P D D^T P z + ||f~||^2 / lambda, and
||x||^2 <= (1 + s) ||x*||^2 + (1 + 1/s) ||E z||^2 (x = x* + Delta + sigma, any s > 0),

    R = lambda D D^T,   Q = Q0 + (f1 / lambda)(1 + 1/s) E^T E,   Q0 = q_scale W^2 > 0,
    beta0 = (f0 + f1 (1 + s) x*_max^2) / lambda,

and Ric(P) = P Pi + Pi^T P + P R P + Q = 0 with P > 0 gives V' <= -alpha_Q V + beta0,
alpha_Q = lambda_min(P^-1/2 Q0 P^-1/2) (eqs. 30-36), so limsup V <= beta = beta0 / alpha_Q,
the ellipsoid z^T P_alpha z <= 1 with P_alpha = alpha_Q P / beta0 attracts every trajectory
and limsup ||x - x*|| <= sqrt(beta lambda_max(E P^-1 E^T)).

The paper's R of eq. (17) carries the f1 terms; they multiply z, not P z, so they belong in Q.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from biped_adrc.api import Design, DesignError, Tuner, bandwidth_poles, check_hurwitz, controller_gains, observer_gains

from ._error_system import BoundParams, ErrorSystem, balancing, certify_each, error_systems, golden_section

RESIDUAL_TOLERANCE = 1e-8     # relative to ||Q|| + ||P|| (||Pi|| + ||R|| ||P||)


def _shown(values, count: int = 4) -> str:
    vals = sorted(np.asarray(values, dtype=complex), key=lambda e: abs(e.real))[:count]
    return ", ".join(f"{e.real:.4g}{e.imag:+.4g}j" for e in vals)


def solve_riccati(Pi: np.ndarray, R: np.ndarray, Q: np.ndarray, what: str = "the error system",
                  t: np.ndarray | None = None) -> np.ndarray:
    """The stabilising solution of P Pi + Pi^T P + P R P + Q = 0 (eq. 18), from the stable
    invariant subspace of the Hamiltonian [[Pi, R], [-Q, -Pi^T]] (ordered real Schur form):
    P = U21 U11^-1, symmetrised; the residual is checked. ``t``: balancing(Pi), if known."""
    # Diagonal balancing z = T z_b first. In z_b: Pi_b = T^-1 Pi T, R_b = T^-1 R T^-T, Q_b = T Q T.
    t = balancing(Pi) if t is None else t
    Pi_b, R_b, Q_b = Pi * np.outer(1.0 / t, t), R / np.outer(t, t), Q * np.outer(t, t)
    P_b = _solve_balanced(Pi_b, R_b, Q_b, what)
    P = P_b / np.outer(t, t)
    P = 0.5 * (P + P.T)
    res = P_b @ Pi_b + Pi_b.T @ P_b + P_b @ R_b @ P_b + Q_b
    size = np.linalg.norm(Q_b) + np.linalg.norm(P_b) * (2 * np.linalg.norm(Pi_b) + np.linalg.norm(R_b) * np.linalg.norm(P_b))
    if np.linalg.norm(res) > RESIDUAL_TOLERANCE * size:
        raise DesignError(f"Riccati equation (18) of {what}: residual {np.linalg.norm(res):.3g} is too large "
                          f"(relative {np.linalg.norm(res) / size:.3g})")
    return P


def _solve_balanced(Pi, R, Q, what):
    N = Pi.shape[0]
    Ham = np.block([[Pi, R], [-Q, -Pi.T]])
    scale = max(1.0, np.linalg.norm(Ham, 1))
    try:
        T, U, sdim = scipy.linalg.schur(Ham, output="real", sort="lhp")
    except np.linalg.LinAlgError:      # reordering failed: eigenvalues too close to the axis to sort
        T, U, sdim = Ham, None, -1
    eig = np.linalg.eigvals(T)
    on_axis = np.abs(eig.real) <= 1e-10 * scale
    if np.any(on_axis) or sdim != N:
        shown = _shown(eig[on_axis] if np.any(on_axis) else eig)
        raise DesignError(f"Riccati equation (18) of {what} has no stabilising solution: the Hamiltonian has "
                          f"eigenvalues on the imaginary axis ({shown}); lower f1 or q_scale, or change lambda_scale")
    U11, U21 = U[:N, :N], U[N:, :N]
    if np.linalg.cond(U11) > 1e12:
        raise DesignError(f"Riccati equation (18) of {what}: the stable subspace is not a graph (U11 singular, "
                          f"condition {np.linalg.cond(U11):.3g})")
    P = np.linalg.solve(U11.T, U21.T).T
    return 0.5 * (P + P.T)


@dataclass(frozen=True)
class RiccatiParams(BoundParams):
    q_scale: float = field(default=0.1, metadata={"help": "Q0 = q_scale W^2 (see q_weighting)"})
    q_weighting: str = field(default="bandwidth", metadata={
        "help": "'identity': W = I as in eq. (17); 'bandwidth': W scales each error state by the bandwidths "
                "to the unit of a position (Delta_v / w_o, delta_j / w_o^(j+2), sigma_v / w_c)"})
    lambda_scale: float = field(default=0.0, metadata={
        "help": "Young weight lambda (R = lambda D D^T); 0 = search for the smallest tracking bound"})
    form: str = field(default="decoupled", metadata={
        "help": "'decoupled': one Riccati equation per coordinate (N = p+5); 'coupled': one for the robot (N = 4n + n(p+1))"})

    def validate(self) -> None:
        super().validate()
        if self.q_weighting not in ("identity", "bandwidth"):
            raise ValueError(f"key 'q_weighting' = {self.q_weighting!r} is not allowed; allowed: 'identity', 'bandwidth'")
        if not self.q_scale > 0:
            raise ValueError(f"key 'q_scale' must be positive, got {self.q_scale}")
        if not self.lambda_scale >= 0:
            raise ValueError(f"key 'lambda_scale' must be >= 0, got {self.lambda_scale}")


def bandwidth_weight(system: ErrorSystem, observer_bandwidth: float, controller_bandwidth: float) -> np.ndarray:
    """Diagonal W: each error state in the unit of its position (Delta_v / w_o, delta_j / w_o^(j+2),
    sigma_v / w_c), so Q0 = q_scale W^2 weights the states alike after time scaling."""
    per = []
    for label in system.labels:
        state = label.split("[")[0]
        if state == "sigma_v":
            per.append(1.0 / controller_bandwidth)
        elif state == "sigma_q" or state == "Delta_q":
            per.append(1.0)
        elif state == "Delta_v":
            per.append(1.0 / observer_bandwidth)
        else:
            per.append(observer_bandwidth ** -(int(state.split("_")[1]) + 2))
    return np.diag(per)


def riccati_certificate(system: ErrorSystem, f0: float, f1: float, x_star_max: float, Q0: np.ndarray,
                        lam: float, split: float = 1.0) -> dict:
    """Theorem 1 for one error system with the corrected R, Q, beta0 (module docstring)."""
    what = f"'{system.name}'"
    eig = check_hurwitz(system.Pi, f"Pi(H, L, K) of eq. (16) for {what}")
    N, D, E = system.N, system.D, system.E
    R = lam * D @ D.T
    Q = Q0 + (f1 / lam) * (1.0 + 1.0 / split) * E.T @ E
    t = balancing(system.Pi)
    P = solve_riccati(system.Pi, R, Q, what, t)
    # Definiteness and the spectra below in the balanced coordinates of solve_riccati: a
    # diagonal congruence keeps the inertia (Sylvester), and there P is well conditioned
    # while in z its entries span as many decades as the error states do.
    P_b, Q0_b, E_b = P * np.outer(t, t), Q0 * np.outer(t, t), E * t[None, :]
    p_eig = np.linalg.eigvalsh(P_b)
    if p_eig[0] <= 0:
        raise DesignError(f"the Riccati solution P of {what} is not positive definite: smallest eigenvalue "
                          f"{p_eig[0]:.3g} (of {N}, balanced coordinates; largest {p_eig[-1]:.3g})")
    Li = np.linalg.inv(np.linalg.cholesky(P_b))    # P^-1/2 Q0 P^-1/2 ~ L^-1 Q0 L^-T (same spectrum)
    alpha_Q = float(np.linalg.eigvalsh(Li @ Q0_b @ Li.T)[0])
    beta0 = (f0 + f1 * (1.0 + split) * x_star_max ** 2) / lam
    beta = beta0 / alpha_Q
    track = E_b @ (Li.T @ Li) @ E_b.T                # projection of {z^T P z <= 1} onto x - x*
    m = E.shape[0] // 2
    residual = P @ system.Pi + system.Pi.T @ P + P @ R @ P + Q
    return {
        "name": system.name, "N": N, "lambda": lam, "alpha_Q": alpha_Q, "beta0": beta0, "beta": beta,
        "tracking_bound": float(np.sqrt(beta * np.linalg.eigvalsh(track)[-1])),
        "position_bounds": np.sqrt(beta * np.diag(track)[:m]).tolist(),
        "velocity_bounds": np.sqrt(beta * np.diag(track)[m:]).tolist(),
        "residual": float(np.linalg.norm(residual)), "P_min_eigenvalue": float(p_eig[0]),
        "P": P.tolist(), "P_alpha": (P / beta).tolist(), "R": R.tolist(), "Q": Q.tolist(),
        "Pi_eigenvalues": [complex(e) for e in eig], "labels": list(system.labels),
    }


def best_lambda_certificate(system: ErrorSystem, f0, f1, x_star_max, Q0, split=1.0) -> dict:
    """riccati_certificate with lambda chosen (golden section on log lambda over the range
    where the Riccati equation is solvable) for the smallest tracking bound."""
    certs: dict[float, dict | None] = {}

    def bound(log_lam):
        if log_lam not in certs:
            try:
                certs[log_lam] = riccati_certificate(system, f0, f1, x_star_max, Q0, 10.0 ** log_lam, split)
            except DesignError:
                certs[log_lam] = None
        c = certs[log_lam]
        return c["tracking_bound"] if c is not None else np.inf

    grid = np.linspace(-4.0, 9.0, 27)
    values = [bound(x) for x in grid]
    i = int(np.argmin(values))
    if not np.isfinite(values[i]):
        # report the error of a representative lambda
        riccati_certificate(system, f0, f1, x_star_max, Q0, 1.0, split)
    golden_section(bound, grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)], 20)
    return min((c for c in certs.values() if c is not None), key=lambda c: c["tracking_bound"])


def ackermann_gains(order: int, observer_bandwidth: float, controller_bandwidth: float, n: int):
    """Pole-placement gains (eq. 15) as per-coordinate rows H (n, 2), L (n, p+1), K (n, 2)."""
    lo = observer_gains(bandwidth_poles(observer_bandwidth, order + 3))
    k = controller_gains(bandwidth_poles(controller_bandwidth, 2))
    return np.tile(lo[:2], (n, 1)), np.tile(lo[2:], (n, 1)), np.tile(k, (n, 1))


def certify(H, L, K, params: RiccatiParams, names=None, progress=None) -> dict:
    """Theorem 1 certificates for given per-coordinate gains: {'form', 'systems': [...],
    'tracking_bound'} (decoupled: the root sum of squares of the coordinates' bounds)."""
    start = time.perf_counter()
    systems = error_systems(H, L, K, params.form, names)
    certs = []
    solved: dict[tuple[bytes, ...], dict] = {}        # coordinates with the same gains share one solve
    for s in systems:
        if params.q_weighting == "bandwidth":
            W = bandwidth_weight(s, params.observer_bandwidth, params.controller_bandwidth)
            Q0 = params.q_scale * W @ W
        else:
            Q0 = params.q_scale * np.eye(s.N)
        key = (s.Pi.tobytes(), s.D.tobytes(), s.E.tobytes(), Q0.tobytes())
        if key not in solved:
            args = (s, params.f0, params.f1, params.x_star_max, Q0)
            if params.lambda_scale > 0:
                solved[key] = riccati_certificate(*args, params.lambda_scale, params.split)
            else:
                solved[key] = best_lambda_certificate(*args, params.split)
        certs.append({**solved[key], "name": s.name})
        if progress is not None:
            progress(len(certs) / len(systems))
    total = float(np.sqrt(sum(c["tracking_bound"] ** 2 for c in certs)))
    return {"form": params.form, "systems": certs, "tracking_bound": total,
            "alpha_Q": [c["alpha_Q"] for c in certs], "beta": [c["beta"] for c in certs],
            "solve_time": time.perf_counter() - start}


class RiccatiTuner(Tuner):
    """Ackermann gains (eq. 15) with the Theorem 1 certificate (eqs. 16-18, 24-36)."""

    Params = RiccatiParams

    def design(self) -> Design:
        p = self.params
        n = self.context.n
        H, L, K = ackermann_gains(p.order, p.observer_bandwidth, p.controller_bandwidth, n)
        return Design("riccati", H, L, K, certify(H, L, K, p, self.context.nominal.names, self.progress))

    def certify(self, H, L, K, f0) -> dict:
        return certify_each(certify, H, L, K, f0, self.params, self.context.nominal.names)
