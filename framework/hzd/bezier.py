"""Bezier polynomials of degree M on s in [0, 1], the virtual constraints' shape
(Westervelt, Grizzle & Koditschek 2003, eq. 14): b(s) = sum_k alpha_k C(M, k) s^k (1-s)^(M-k).

Their end values and slopes are the coefficients' own: b(0) = alpha_0, b(1) = alpha_M,
b'(0) = M (alpha_1 - alpha_0), b'(1) = M (alpha_M - alpha_(M-1)), which is what lets a gait
be made invariant through the impact by construction (design.py).
"""

from __future__ import annotations

from math import comb

import numpy as np


def basis(s: float, degree: int) -> np.ndarray:
    """The Bernstein polynomials C(M, k) s^k (1-s)^(M-k), k = 0..M, at s."""
    k = np.arange(degree + 1)
    return np.array([comb(degree, i) for i in k]) * s ** k * (1.0 - s) ** (degree - k)


def evaluate(alpha: np.ndarray, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(b, db/ds, d2b/ds2) at s of the Bezier rows ``alpha`` (outputs x (M + 1))."""
    alpha = np.asarray(alpha, dtype=float)
    degree = alpha.shape[-1] - 1
    value = alpha @ basis(s, degree)
    d1 = degree * (np.diff(alpha, axis=-1) @ basis(s, degree - 1)) if degree >= 1 else 0.0 * value
    d2 = (degree * (degree - 1) * (np.diff(alpha, 2, axis=-1) @ basis(s, degree - 2))
          if degree >= 2 else 0.0 * value)
    return value, d1, d2
