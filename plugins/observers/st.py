"""The super-twisting algorithm used as a robust differentiator: the observer the paper
compares against (section 8, refs. [34], [35]; Levant 1998, "Robust exact differentiation
via sliding mode technique").

Per coordinate, with e = z0 - y:

    z0' = z1 - lambda1 L^(1/2) |e|^(1/2) sign(e)
    z1' = -lambda0 L sign(e)

z0 -> q and z1 -> q' in finite time when |q''| <= L. It needs no model and ignores gu,
so it gives no disturbance estimate (rho = None).

L bounds |q''|. The default 200 rad/s^2 is sized for the biped on the paper's gait: the
gait reference (1 s cycle, published angles) asks for up to 170 rad/s^2 at the knees and
90 rad/s^2 at the hips. L can be given per coordinate. A larger L converges faster and
copes with larger accelerations but passes more measurement noise (the error scales with
(L noise)^(1/2)).

Discretisation (``implicit``, the default): one implicit-Euler step per sample with the
set-valued sign (Acary & Brogliato 2010, "Implicit Euler numerical scheme and
chattering-free implementation of sliding mode systems"; Brogliato, Polyakov & Efimov
2020 for the super-twisting algorithm). With the newest sample y_k and w = z0 + T z1 - y_k
the step solves e + T k1 |e|^(1/2) s + T^2 k2 s = w, s in Sgn(e) (k1 = lambda1 L^(1/2),
k2 = lambda0 L), in closed form: s = clip(w / (T^2 k2), -1, 1) and |e|^(1/2) the positive
root of a quadratic. The sign is that of the new error and set-valued (any s in [-1, 1] on
the sliding set, where e = 0 exactly), so z1 does not chatter: at 5 ms on y = sin t (L = 1.2)
its error is T/2 |y''| (the lag of a backward difference) with a total variation equal to
cos t's, where one explicit Euler step per sample has twice the variation and five times
the error.
``euler``: explicit Euler in ``substeps`` sub-steps per period over the sample linearly
interpolated from the previous one (holding it makes a staircase the differentiator sees
as impulses of q'', with ten times the error).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from biped_adrc.observer import Observer
from biped_adrc.types import Estimate

from ._discrete import per_coordinate, validated

DISCRETISATIONS = ("implicit", "euler")


@dataclass(frozen=True)
class SuperTwistingParams:
    lipschitz: float | tuple[float, ...] = field(default=200.0, metadata={
        "help": "L, a bound on |q''|; one value or one per coordinate", "unit": "rad/s^2"})
    lambda1: float = field(default=1.5, metadata={"help": "gain of the |e|^(1/2) term (Levant 1998)"})
    lambda0: float = field(default=1.1, metadata={"help": "gain of the integrated sign term (Levant 1998)"})
    discretisation: str = field(default="implicit", metadata={
        "help": "'implicit': chattering-free implicit Euler step (default); 'euler': explicit Euler sub-steps"})
    substeps: int = field(default=10, metadata={"help": "explicit Euler sub-steps per control period ('euler' only)"})

    def validate(self) -> None:
        if self.discretisation not in DISCRETISATIONS:
            raise ValueError(f"key 'discretisation' = {self.discretisation!r} is not allowed; allowed: "
                             + ", ".join(map(repr, DISCRETISATIONS)))
        if isinstance(self.substeps, bool) or not isinstance(self.substeps, int) or self.substeps < 1:
            raise ValueError(f"key 'substeps' must be a positive integer, got {self.substeps!r}")
        if not (self.lambda1 > 0 and self.lambda0 > 0):
            raise ValueError(f"keys 'lambda1', 'lambda0' must be positive, got {self.lambda1}, {self.lambda0}")
        if not np.all(np.asarray(self.lipschitz, dtype=float) > 0):
            raise ValueError(f"key 'lipschitz' must be positive, got {self.lipschitz}")


class SuperTwistingObserver(Observer):
    """Super-twisting differentiator: Estimate(q=z0, v=z1, rho=None)."""

    Params = SuperTwistingParams

    def __init__(self, params: SuperTwistingParams, context):
        super().__init__(validated(params), context)
        self.n, self.T = context.n, float(context.period)
        L = per_coordinate(params.lipschitz, self.n, "lipschitz")
        self.k1 = params.lambda1 * np.sqrt(L)      # lambda1 L^(1/2)
        self.k2 = params.lambda0 * L               # lambda0 L
        T = self.T
        self._half_Tk1 = 0.5 * T * self.k1
        self._half_Tk1_sq = self._half_Tk1 ** 2
        self._T2k2 = T * T * self.k2
        self._inv_T2k2 = 1.0 / self._T2k2
        self._Tk2 = T * self.k2
        self._implicit = params.discretisation == "implicit"
        self._tau = T / params.substeps
        self._fractions = np.arange(1, params.substeps + 1) / params.substeps
        self.z0 = np.zeros(self.n)
        self.z1 = np.zeros(self.n)
        self._y_prev = np.zeros(self.n)

    def reset(self, t0: float, y0: np.ndarray) -> Estimate:
        self.z0 = np.array(y0, dtype=float)
        self.z1 = np.zeros(self.n)
        self._y_prev = self.z0.copy()
        return Estimate(q=self.z0.copy(), v=self.z1.copy(), rho=None)

    def update(self, t: float, y: np.ndarray, gu: np.ndarray) -> Estimate:
        if self._implicit:
            self._implicit_step(np.asarray(y, dtype=float))
        else:
            self._euler_steps(np.asarray(y, dtype=float))
        return Estimate(q=self.z0, v=self.z1, rho=None)   # fresh arrays every step, never mutated

    def _implicit_step(self, y: np.ndarray) -> None:
        w = self.z0 + self.T * self.z1 - y
        s = np.minimum(np.maximum(w * self._inv_T2k2, -1.0), 1.0)       # s in Sgn(e_k)
        excess = np.maximum(np.abs(w) - self._T2k2, 0.0)                # 0 on the sliding set
        root = np.sqrt(self._half_Tk1_sq + excess) - self._half_Tk1     # |e_k|^(1/2)
        self.z0 = y + s * (root * root)
        self.z1 = self.z1 - self._Tk2 * s

    def _euler_steps(self, y: np.ndarray) -> None:
        z0, z1, tau, dy = self.z0, self.z1, self._tau, y - self._y_prev
        for f in self._fractions:
            e = z0 - (self._y_prev + f * dy)
            s = np.sign(e)
            z0 = z0 + tau * (z1 - self.k1 * np.sqrt(np.abs(e)) * s)
            z1 = z1 - tau * self.k2 * s
        self.z0, self.z1, self._y_prev = z0, z1, y.copy()
