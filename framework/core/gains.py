"""Linear gain design: Ackermann's formula (eq. 15) and the chain-of-integrators forms.

Every coordinate of eq. (5)/(12) is a chain of integrators, so a gain vector is fixed by
the characteristic polynomial it must produce; Ackermann's formula gives it for any
single-input pair (A, b). The observer gain is the dual (Ackermann on (A^T, c)).
"""

from __future__ import annotations

import numpy as np

from .errors import ConfigError, DesignError


def poly_from_poles(poles) -> np.ndarray:
    """Monic characteristic polynomial coefficients [1, a1, ..., an] (real for conjugate pairs)."""
    c = np.poly(np.asarray(poles, dtype=complex))
    if np.max(np.abs(c.imag)) > 1e-9 * max(1.0, np.max(np.abs(c.real))):
        raise DesignError(f"poles {list(poles)} are not closed under complex conjugation")
    return c.real


def ackermann(A: np.ndarray, b: np.ndarray, poles) -> np.ndarray:
    """Row gain k with eig(A - b k) = poles, by Ackermann's formula (eq. 15):
    k = [0 ... 0 1] S^-1 nu(A), S = [b, Ab, ..., A^(n-1) b], nu the desired polynomial."""
    A = np.asarray(A, float)
    b = np.asarray(b, float).reshape(-1, 1)
    n = A.shape[0]
    if len(poles) != n:
        raise DesignError(f"{len(poles)} poles given for a system of order {n}")
    S = np.hstack([np.linalg.matrix_power(A, i) @ b for i in range(n)])
    if np.linalg.matrix_rank(S) < n:
        raise DesignError(f"the pair (A, b) is not controllable (rank of [b Ab ...] is {np.linalg.matrix_rank(S)} < {n})")
    coeffs = poly_from_poles(poles)
    nu = sum(c * np.linalg.matrix_power(A, n - i) for i, c in enumerate(coeffs))
    e_last = np.zeros((1, n))
    e_last[0, -1] = 1.0
    return (e_last @ np.linalg.solve(S, nu)).ravel()


def chain(order: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The integrator chain of that order: (A, b, c) with x1' = x2, ..., xn' = u, y = x1."""
    A = np.eye(order, k=1)
    b = np.zeros(order)
    b[-1] = 1.0
    c = np.zeros(order)
    c[0] = 1.0
    return A, b, c


def controller_gains(poles) -> np.ndarray:
    """K for one coordinate (eq. 15): u = -K [e, e'] places eig(A - B K) at ``poles``."""
    A, b, _ = chain(len(poles))
    return ackermann(A, b, poles)


def observer_ackermann(A: np.ndarray, c: np.ndarray, poles) -> np.ndarray:
    """Column gain l with eig(A - l c) = poles: Ackermann on the dual pair (A^T, c^T)."""
    A = np.asarray(A, float)
    c = np.asarray(c, float).ravel()
    n = A.shape[0]
    O = np.vstack([c @ np.linalg.matrix_power(A, i) for i in range(n)])
    if len(poles) == n and np.linalg.matrix_rank(O) < n:
        raise DesignError(f"the pair (A, c) is not observable (rank of [c; cA; ...] is {np.linalg.matrix_rank(O)} < {n})")
    return ackermann(A.T, c, poles)


def observer_gains(poles) -> np.ndarray:
    """Injection gains [h1, h2, l0, ..., lp] for one coordinate of the GPI observer (eq. 12)
    of order len(poles) = p + 3: eig(A_o - l c) = poles, by Ackermann on the dual pair."""
    A, _, c = chain(len(poles))
    return observer_ackermann(A, c, poles)


def bandwidth_poles(omega: float, count: int) -> list[float]:
    """All poles at -omega (the 'bandwidth' parametrisation of Gao)."""
    if not omega > 0:
        raise DesignError(f"bandwidth must be positive, got {omega}")
    return [-float(omega)] * count


def check_hurwitz(M: np.ndarray, what: str) -> np.ndarray:
    eig = np.linalg.eigvals(M)
    if np.max(eig.real) >= 0:
        shown = ", ".join(f"{e.real:.4g}{e.imag:+.4g}j" for e in sorted(eig, key=lambda e: -e.real)[:4])
        raise DesignError(f"{what} is not Hurwitz: eigenvalues with the largest real part are {shown}")
    return eig


# --- the gains a plugin declares (Observer.gains, Controller.gains) -------------------------

def declared_gains(plugin) -> dict[str, np.ndarray]:
    """The named gains ``plugin`` declares, as arrays; {} for a plugin that declares none (or
    one written for API 1.2 that keeps an attribute of that name instead)."""
    gains = getattr(plugin, "gains", None)
    if not callable(gains):
        return {}
    return {name: np.asarray(value) for name, value in (gains() or {}).items()}


def common_bandwidth(poles) -> float | None:
    """The bandwidth of the poles when they are all one real pole -w (the bandwidth
    parametrisation of Gao: (s + w)^k), else None."""
    if poles is None or np.size(poles) == 0:
        return None
    p = np.asarray(poles).ravel()
    first = p[0]
    if np.iscomplexobj(p) and np.any(p.imag != 0.0):
        return None
    if not np.all(p == first) or not first.real < 0:
        return None
    return float(-first.real)


def gains_not_settable(cls, kind: str) -> ConfigError:
    """The error of a plugin that takes no designed gains (its gains_table is not given)."""
    return ConfigError(f"{kind} {cls.__qualname__} takes no designed gains (it defines no gains_table); "
                       "use one that does, e.g. gpi and adrc", "--gains-out")
