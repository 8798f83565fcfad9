"""The input gain g(q) of eq. (5): how the actuator command enters q''.

With the nominal model, g(q) = M(q)^-1 S (S selects the actuated coordinates), so the
observer sees the acceleration the command causes and the controller inverts the
actuated block g_aa(q) = (M^-1)_aa (eq. 13). With ``constant``, g = b0 * S: the plain
ADRC choice that needs no model at all.
"""

from __future__ import annotations

import numpy as np

from .limits import Saturation
from .robot import Robot
from .tick_kernel import KernelUnavailable, TickKernel

try:
    # The LAPACK (gesv) kernel behind np.linalg.inv, without its wrapper's type checks and
    # error-state context: the same inverse, bit for bit, in half the time of a 7 x 7 call.
    # A mass matrix (and any principal block of its inverse) is positive definite, so the
    # wrapper's singular-matrix error cannot occur here.
    from numpy.linalg import _umath_linalg

    def inverse(a: np.ndarray) -> np.ndarray:
        """np.linalg.inv(a) of a float64 matrix, bit for bit (no singularity check)."""
        return _umath_linalg.inv(a, signature="d->d")
except ImportError:  # pragma: no cover - a numpy without the private module
    inverse = np.linalg.inv


class InputGain:
    """Evaluated once per tick at the measured position (eq. 13 uses g(x_a))."""

    def __init__(self, robot: Robot, actuated: np.ndarray, kind: str = "mass_matrix", b0: float = 1.0):
        self.robot = robot
        self.actuated = np.asarray(actuated, dtype=int)
        self.kind = kind
        self.b0 = float(b0)
        self.n = robot.n
        self.m = len(self.actuated)
        self._S = np.zeros((self.n, self.m))
        self._S[self.actuated, np.arange(self.m)] = 1.0
        self._full = kind != "constant" and bool(self.m == self.n and np.all(self.actuated == np.arange(self.n)))
        self._constant = (self.b0 * self._S, np.eye(self.m) / self.b0)

    def at(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return (g, g_aa^-1): g is n x m, g_aa^-1 is m x m."""
        if self._full:
            # g = M^-1, so g^-1 = M: one CRBA instead of an inverse and an inversion.
            M = self.robot.mass_matrix(q)
            return inverse(M), M
        if self.kind == "constant":
            g, g_inv = self._constant
            return g.copy(), g_inv.copy()
        Minv = self.robot.mass_matrix_inverse(q)
        g = Minv[:, self.actuated]
        return g, inverse(g[self.actuated])

    def compiled_tick(self, observer_form, law_form, saturation) -> TickKernel | None:
        """The tick compiled for an observer's and a law's linear forms (model/tick_kernel.py),
        or None where it does not apply (a form missing, g not M^-1 on every coordinate, another
        saturation) or cannot run here: the tick then runs in Python, with the same numbers."""
        if observer_form is None or law_form is None or not self._full or type(saturation) is not Saturation:
            return None
        try:
            return TickKernel(self.robot, observer_form, law_form, saturation.limit)
        except KernelUnavailable:
            return None
