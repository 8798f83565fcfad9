"""The super-twisting algorithm, in the two roles the sliding-mode literature gives it.

``variant = "differentiator"`` (the default: what the paper compares against, section 8,
"a multivariable super-twisting algorithm (ST) used as a robust differentiator" [34], [35];
Levant 1998, "Robust exact differentiation via sliding mode technique"). Per coordinate,
with e = z0 - y:

    z0' = z1 - k1 |e|^(1/2) sign(e)
    z1' = -k2 sign(e)

z0 -> q and z1 -> q' in finite time when |q''| <= L. It needs no model and ignores gu, so
it gives no disturbance estimate (rho = None), and eq. (13) fed by it cancels nothing.

``variant = "observer"``: the second-order sliding-mode observer for mechanical systems
(Davila, Fridman & Levant 2005, "Second-order sliding-mode observer for mechanical
systems", IEEE TAC 50(11)) on the nominal model q'' = g(q)u, the lumped disturbance rho0
of eq. (5) unknown:

    q-hat' = v-hat - k1 |e|^(1/2) sign(e)
    v-hat' = gu - k2 sign(e)

The error (q-hat - q, v-hat - v) is the super-twisting algorithm perturbed by rho0, so it
reaches zero in finite time when |rho0| <= L; on the sliding set the injection -k2 sign(e)
takes its equivalent value, which is rho0 (Utkin's equivalent control: Davila et al.,
section IV, identify the disturbance from it through a first-order low-pass filter).
rho0-hat is that injection, through a first-order filter of time constant
``filter_time`` (0: none; the implicit step gives the equivalent value without chattering).

Gains: k1 = lambda1 L^(1/2), k2 = lambda0 L (Levant 1998). L bounds |q''| for the
differentiator and |rho0| = |q'' - g(q)u| for the observer; one value or one per coordinate.
A larger L converges faster and copes with larger accelerations (disturbances) but passes
more measurement noise (the error scales with (L noise)^(1/2)).

Discretisation (``implicit``, the default): one implicit-Euler step per sample with the
set-valued sign (Acary & Brogliato 2010, "Implicit Euler numerical scheme and
chattering-free implementation of sliding mode systems"; Brogliato, Polyakov & Efimov
2020 for the super-twisting algorithm). With the newest sample y_k and the prediction
w = z0 + T z1 - y_k, the step solves e + T k1 |e|^(1/2) s + T^2 k2 s = w, s in Sgn(e), in
closed form: s = clip(w / (T^2 k2), -1, 1) and |e|^(1/2) the positive root of a quadratic.
The observer integrates the held gu exactly (w = z0 + T z1 + T^2/2 gu - y_k) and the
injection -k2 s semi-implicitly, as above: on the sliding set that is deadbeat (a velocity
error is gone in one period) and identifies a constant rho0 exactly, with z1 lagging v by
T/2 rho0, which the estimate adds back (v-hat = z1 + T/2 rho0-hat; holding the injection
exactly as well would leave the sliding set a mode of -1: chattering that never decays). The sign is that of the new error and
set-valued (any s in [-1, 1] on the sliding set, where e = 0 exactly), so z1 does not
chatter: at 5 ms on y = sin t (L = 1.2) its error is T/2 |y''| (the lag of a backward
difference) with a total variation equal to cos t's, where one explicit Euler step per
sample has twice the variation and five times the error.
``euler``: explicit Euler in ``substeps`` sub-steps per period over the sample linearly
interpolated from the previous one (holding it makes a staircase the differentiator sees
as impulses of q'', with ten times the error); the observer's injection is averaged over
the sub-steps, and chatters, so give it a filter.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from biped_adrc.api import Estimate, Observer

from ._discrete import per_coordinate, validated

VARIANTS = ("differentiator", "observer")
DISCRETISATIONS = ("implicit", "euler")


@dataclass(frozen=True)
class SuperTwistingParams:
    variant: str = field(default="differentiator", metadata={
        "help": "'differentiator': Levant's, no model, no disturbance estimate (the paper's, section 8); "
                "'observer': on the nominal model with the applied g(q)u, rho0-hat from the equivalent "
                "output injection (Davila, Fridman & Levant 2005)"})
    lipschitz: float | tuple[float, ...] = field(default=200.0, metadata={
        "help": "L: a bound on |q''| (differentiator) or on |rho0| = |q'' - g(q)u| (observer); "
                "one value or one per coordinate", "unit": "rad/s^2"})
    lambda1: float = field(default=1.5, metadata={"help": "gain of the |e|^(1/2) term (Levant 1998)"})
    lambda0: float = field(default=1.1, metadata={"help": "gain of the integrated sign term (Levant 1998)"})
    filter_time: float = field(default=0.0, metadata={
        "help": "'observer' only: time constant of the first-order filter that takes rho0-hat from "
                "the output injection; 0: none", "unit": "s"})
    discretisation: str = field(default="implicit", metadata={
        "help": "'implicit': chattering-free implicit Euler step (default); 'euler': explicit Euler sub-steps"})
    substeps: int = field(default=10, metadata={"help": "explicit Euler sub-steps per control period ('euler' only)"})

    def validate(self) -> None:
        for key, value, allowed in (("variant", self.variant, VARIANTS),
                                    ("discretisation", self.discretisation, DISCRETISATIONS)):
            if value not in allowed:
                raise ValueError(f"key '{key}' = {value!r} is not allowed; allowed: " + ", ".join(map(repr, allowed)))
        if isinstance(self.substeps, bool) or not isinstance(self.substeps, int) or self.substeps < 1:
            raise ValueError(f"key 'substeps' must be a positive integer, got {self.substeps!r}")
        if not (self.lambda1 > 0 and self.lambda0 > 0):
            raise ValueError(f"keys 'lambda1', 'lambda0' must be positive, got {self.lambda1}, {self.lambda0}")
        if not np.all(np.asarray(self.lipschitz, dtype=float) > 0):
            raise ValueError(f"key 'lipschitz' must be positive, got {self.lipschitz}")
        if not self.filter_time >= 0:
            raise ValueError(f"key 'filter_time' must be >= 0 s, got {self.filter_time!r}")


class SuperTwistingObserver(Observer):
    """Super-twisting differentiator, Estimate(q=z0, v=z1, rho=None), or observer,
    Estimate(q-hat, v-hat, rho0-hat) with ``stacked`` for eq. (13)."""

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
        self.model_based = params.variant == "observer"
        self._T2k2 = T * T * self.k2
        self._inv_T2k2 = 1.0 / self._T2k2
        self._Tk2 = T * self.k2
        self._implicit = params.discretisation == "implicit"
        self._tau = T / params.substeps
        self._fractions = np.arange(1, params.substeps + 1) / params.substeps
        # the exact first-order filter over one period of a held injection
        self._blend = 1.0 - np.exp(-T / params.filter_time) if params.filter_time > 0 else 1.0
        self.z0 = np.zeros(self.n)
        self.z1 = np.zeros(self.n)
        self.rho = np.zeros(self.n)
        self.injection = np.zeros(self.n)       # the observer's output injection into v-hat' last period
        self._half_T = 0.5 * T if params.discretisation == "implicit" else 0.0
        self._y_prev = np.zeros(self.n)

    def gains(self) -> dict[str, np.ndarray]:
        """``k1`` = lambda1 L^(1/2) and ``k2`` = lambda0 L of each coordinate."""
        return {"k1": self.k1, "k2": self.k2}

    def reset(self, t0: float, y0: np.ndarray) -> Estimate:
        self.z0 = np.array(y0, dtype=float)
        self.z1 = np.zeros(self.n)
        self.rho = np.zeros(self.n)
        self.injection = np.zeros(self.n)
        self._y_prev = self.z0.copy()
        return self._estimate()

    def update(self, t: float, y: np.ndarray, gu: np.ndarray) -> Estimate:
        y = np.asarray(y, dtype=float)
        drive = np.asarray(gu, dtype=float) if self.model_based else None
        sign = self._implicit_step(y, drive) if self._implicit else self._euler_steps(y, drive)
        if self.model_based:
            self.injection = -self.k2 * sign
            self.rho = self.rho + self._blend * (self.injection - self.rho)
        return self._estimate()

    def _estimate(self) -> Estimate:
        if not self.model_based:
            return Estimate(q=self.z0, v=self.z1, rho=None)   # fresh arrays every step, never mutated
        n = self.n
        stacked = np.empty(3 * n)
        stacked[:n] = self.z0
        stacked[n:2 * n] = self.z1 + self._half_T * self.injection
        stacked[2 * n:] = self.rho
        return Estimate(stacked[:n], stacked[n:2 * n], stacked[2 * n:], stacked)

    def _implicit_step(self, y: np.ndarray, gu: np.ndarray | None) -> np.ndarray:
        """One implicit step; returns s, the sign of the new error (in [-1, 1] on the sliding set)."""
        T = self.T
        if gu is None:
            z1 = self.z1
            w = self.z0 + T * z1 - y
        else:
            z1 = self.z1 + T * gu
            w = self.z0 + T * (self.z1 + 0.5 * T * gu) - y
        s = np.minimum(np.maximum(w * self._inv_T2k2, -1.0), 1.0)       # s in Sgn(e_k)
        excess = np.maximum(np.abs(w) - self._T2k2, 0.0)                # 0 on the sliding set
        root = np.sqrt(self._half_Tk1_sq + excess) - self._half_Tk1     # |e_k|^(1/2)
        self.z0 = y + s * (root * root)
        self.z1 = z1 - self._Tk2 * s
        return s

    def _euler_steps(self, y: np.ndarray, gu: np.ndarray | None) -> np.ndarray:
        """``substeps`` explicit steps; returns the sign averaged over them."""
        z0, z1, tau, dy = self.z0, self.z1, self._tau, y - self._y_prev
        signs = np.zeros(self.n)
        for f in self._fractions:
            e = z0 - (self._y_prev + f * dy)
            s = np.sign(e)
            z0 = z0 + tau * (z1 - self.k1 * np.sqrt(np.abs(e)) * s)
            z1 = z1 - tau * self.k2 * s if gu is None else z1 + tau * (gu - self.k2 * s)
            signs += s
        self.z0, self.z1, self._y_prev = z0, z1, y.copy()
        return signs / len(self._fractions)
