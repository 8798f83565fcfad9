"""Periodic piecewise cubic Hermite interpolation on a uniform phase grid (section 7), its
knot slopes from PCHIP (the paper's) or from the periodic cubic spline.

``pchip``: the paper interpolates tabulated gait angles with MATLAB's ``interp1(..., 'cubic')``, which
is PCHIP: a piecewise cubic Hermite interpolant whose knot slopes follow Fritsch and Carlson
(the weighted-harmonic-mean rule of Fritsch and Butland, the one MATLAB's ``pchip`` and
SciPy's ``PchipInterpolator`` use at interior knots). Plain PCHIP uses one-sided formulas at
the two ends and is not periodic; here every knot, the first and last included, gets the
interior formula with its neighbours taken cyclically (``np.roll``). That is exactly PCHIP of
the table padded with wrapped samples, so value and slope match across phase 0 = 1 and the
cycle is C1. The second derivative (s(x*) of eq. 14) is the analytic one of each cubic:
piecewise linear in time, bounded, with jumps at the knots (PCHIP is only C1).

``spline``: the periodic C2 cubic spline (de Boor, "A Practical Guide to Splines", ch. IV):
the knot slopes m solve the cyclic tridiagonal system m_{k-1} + 4 m_k + m_{k+1} =
3 (y_{k+1} - y_{k-1}) / h, which makes the second derivative continuous at every knot, the
wrap included, so s(x*) is continuous (piecewise linear without jumps). It is not shape
preserving: it may overshoot a table value between knots.
"""

from __future__ import annotations

import numpy as np


def _pchip_slopes(secant_before: np.ndarray, secant_after: np.ndarray) -> np.ndarray:
    """Knot slopes on a uniform grid: the harmonic mean of the two secants when they have
    the same strict sign, zero at a local extremum or a flat segment (monotonicity)."""
    same_sign = secant_before * secant_after > 0.0
    safe_sum = np.where(same_sign, secant_before + secant_after, 1.0)
    return np.where(same_sign, 2.0 * secant_before * secant_after / safe_sum, 0.0)


def _spline_slopes(y: np.ndarray) -> np.ndarray:
    """Knot slopes (per unit phase) of the periodic C2 cubic spline through each row of y."""
    n = y.shape[1]
    A = 4.0 * np.eye(n) + np.roll(np.eye(n), 1, axis=1) + np.roll(np.eye(n), -1, axis=1)
    rhs = 3.0 * n * (np.roll(y, -1, axis=1) - np.roll(y, 1, axis=1))
    return np.linalg.solve(A, rhs.T).T


INTERPOLATIONS = ("pchip", "spline")


class PeriodicCubic:
    """Rows of periodic signals y(phase), phase in cycles (period 1), from samples taken at
    phase k/N, k = 0..N-1 (the sample at phase 1 is the one at phase 0); ``interpolation``
    chooses the knot slopes: 'pchip' (C1, shape preserving) or 'spline' (C2).

    Each interval k holds y = c0 + c1 s + c2 s^2 + c3 s^3 in the local coordinate
    s = N*phase - k in [0, 1); :meth:`evaluate` returns y, dy/dphase and d2y/dphase2.
    """

    def __init__(self, samples: np.ndarray, interpolation: str = "pchip"):
        y = np.atleast_2d(np.asarray(samples, dtype=float))
        if y.shape[1] < 3:
            raise ValueError("a periodic cubic needs at least 3 samples per cycle")
        if interpolation not in INTERPOLATIONS:
            raise ValueError(f"interpolation {interpolation!r} is not one of {INTERPOLATIONS}")
        self.samples = y
        self.rows, self.knots = y.shape
        n = self.knots
        y_next = np.roll(y, -1, axis=1)
        secant = (y_next - y) * n                    # (y_{k+1} - y_k) / h, h = 1/n, cyclic
        slope = (_pchip_slopes(np.roll(secant, 1, axis=1), secant) if interpolation == "pchip"
                 else _spline_slopes(y))
        m0 = slope / n                               # slopes in the local coordinate s
        m1 = np.roll(slope, -1, axis=1) / n
        c2 = 3.0 * (y_next - y) - 2.0 * m0 - m1
        c3 = 2.0 * (y - y_next) + m0 + m1
        self.slopes = slope
        self.coefficients = np.stack([y, m0, c2, c3], axis=-1)     # (rows, knots, 4)
        self._coef = self.coefficients.reshape(-1, 4)               # for one-gather lookup
        # Exact cycle mean: the integral of each cubic over its interval.
        self.mean = (y + m0 / 2.0 + c2 / 3.0 + c3 / 4.0).mean(axis=1)

    def evaluate(self, rows: np.ndarray, phase: np.ndarray):
        """(y, dy/dphase, d2y/dphase2) of signal ``rows[i]`` at ``phase[i]`` (any real)."""
        n = self.knots
        u = np.asarray(phase, dtype=float) * n
        cell = np.floor(u)
        s = u - cell
        c = self._coef[rows * n + cell.astype(np.intp) % n]
        c0, c1, c2, c3 = c[:, 0], c[:, 1], c[:, 2], c[:, 3]
        y = c0 + s * (c1 + s * (c2 + s * c3))
        dy = n * (c1 + s * (2.0 * c2 + 3.0 * s * c3))
        d2y = (n * n) * (2.0 * c2 + 6.0 * s * c3)
        return y, dy, d2y

    def cell_polynomials(self, rows: np.ndarray, shifts: np.ndarray) -> np.ndarray:
        """(knots, 3, len(rows), 4): for base interval k, the coefficients in (1, s, s^2, s^3)
        of y, dy/dphase and d2y/dphase2 of signal ``rows[i]`` on interval k + shifts[i].

        When signals are offset by whole intervals they share the local coordinate s, so
        one small matrix product evaluates all of them (the per-tick fast path).
        """
        n = self.knots
        cells = (np.arange(n)[:, None] + np.asarray(shifts, dtype=np.intp)[None, :]) % n
        c = self.coefficients[np.asarray(rows, dtype=np.intp)[None, :], cells]   # (n, m, 4)
        out = np.zeros((n, 3) + c.shape[1:])
        out[:, 0] = c
        out[:, 1, :, :3] = n * c[..., 1:] * np.array([1.0, 2.0, 3.0])
        out[:, 2, :, :2] = n * n * c[..., 2:] * np.array([2.0, 6.0])
        return out
