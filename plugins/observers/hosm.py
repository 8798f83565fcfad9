"""Levant's arbitrary-order robust exact differentiator (Levant 2003, "Higher-order sliding
modes, differentiation and output-feedback control"), recursive form, as a high-order
sliding-mode observer to compare with eq. (12).

Order k (2..5) per coordinate, with |q^(k+1)| <= L and v_{-1} = y:

    z_i' = v_i,  v_i = -lambda_{k-i} L^(1/(k-i+1)) |z_i - v_{i-1}|^((k-i)/(k-i+1)) sign(z_i - v_{i-1}) + z_{i+1}
    z_k' = -lambda_0 L sign(z_k - v_{k-1})

z_i -> q^(i) in finite time. As a pure differentiator (``known_input = false``) the
estimate is q = z0, v = z1 and rho = z2 - gu: the acceleration not explained by the
applied input, i.e. the lumped disturbance of eq. (12). But the command changes at every
sample, so q'' jumps and no finite L bounds the third derivative there; cancelling
z2 - gu in eq. (13) then closes a fast algebraic loop through the differentiator's
transient, which diverges on the biped. By default (``known_input = true``) the applied
input drives the chain, z1' = v1 + gu, as in a sliding-mode observer of a mechanical
system: z2 -> rho directly and L bounds |rho^(k-1)|, a property of the disturbance
rather than of the command.

L bounds |q^(k+1)|, so its unit depends on k. The default 3000 is sized for k = 2 on the
biped: the gait reference's jerk reaches 3200 rad/s^3 at the knees (1500 at the hips)
between the knots of its cubic interpolation (where q'' itself jumps; no finite L covers
those instants, nor the steps of a held command).

Discretisation (``taylor``, the default; Livne & Levant 2014, "Proper discretization of
homogeneous differentiators"): in each sub-step of length tau,

    z_i <- z_i + tau v_i + sum_{j=2}^{k-i} tau^j / j! z_{i+j},

i.e. Z <- exp(tau S) Z + tau (v - S Z) with S the chain's shift, which keeps the accuracy
of z_i of order tau^(k+1-i). The ``substeps`` sub-steps of a period read the sample
linearly interpolated from the previous one (a held sample is a staircase: at 5 ms it
makes the q' error 50x larger), and each sub-step's newest reading makes the state an
estimate one sub-step ahead, which is referred back to the sample time with the exact
inverse exp(-tau S). ``euler``: plain explicit Euler sub-steps on the same samples, for
comparison (accuracy of z1 of order tau only).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from biped_adrc.api import Estimate, Observer

from ._discrete import chain_exponential, per_coordinate, validated

LEVANT_GAINS = (1.1, 1.5, 2.0, 3.0, 5.0, 7.0)   # lambda_0 .. lambda_5
DISCRETISATIONS = ("taylor", "euler")


@dataclass(frozen=True)
class LevantParams:
    order: int = field(default=2, metadata={"help": "differentiation order k (2..5): estimates q, q', ..., q^(k)"})
    lipschitz: float | tuple[float, ...] = field(default=3000.0, metadata={
        "help": "L, a bound on |q^(k+1)|; one value or one per coordinate", "unit": "rad/s^(k+1)"})
    gains: tuple[float, ...] = field(default=LEVANT_GAINS, metadata={
        "help": "lambda_0 .. lambda_k (Levant's values for k <= 5 by default)"})
    discretisation: str = field(default="taylor", metadata={
        "help": "'taylor': Livne-Levant Taylor-corrected steps (default); 'euler': plain explicit Euler"})
    substeps: int = field(default=10, metadata={"help": "sub-steps per control period"})
    known_input: bool = field(default=True, metadata={
        "help": "true: the applied g(q)u drives the chain (z1' = v1 + gu), so z2 estimates the lumped "
                "disturbance itself and L bounds its derivatives; false: a pure differentiator of y, rho = z2 - gu"})

    def validate(self) -> None:
        if isinstance(self.order, bool) or not isinstance(self.order, int) or not 2 <= self.order <= 5:
            raise ValueError(f"key 'order' must be an integer from 2 to 5, got {self.order!r}")
        if self.discretisation not in DISCRETISATIONS:
            raise ValueError(f"key 'discretisation' = {self.discretisation!r} is not allowed; allowed: "
                             + ", ".join(map(repr, DISCRETISATIONS)))
        if isinstance(self.substeps, bool) or not isinstance(self.substeps, int) or self.substeps < 1:
            raise ValueError(f"key 'substeps' must be a positive integer, got {self.substeps!r}")
        if len(self.gains) < self.order + 1 or not all(g > 0 for g in self.gains):
            raise ValueError(f"key 'gains' needs {self.order + 1} positive values lambda_0..lambda_k, "
                             f"got {list(self.gains)}")
        if not np.all(np.asarray(self.lipschitz, dtype=float) > 0):
            raise ValueError(f"key 'lipschitz' must be positive, got {self.lipschitz}")


def _signed_power(a: float):
    """e -> |e|^a sign(e), with the cheaper square and cube roots where they apply."""
    if a == 0.5:
        return lambda e: np.copysign(np.sqrt(np.abs(e)), e)
    if abs(a - 2.0 / 3.0) < 1e-15:
        def two_thirds(e):
            c = np.cbrt(e)
            return c * np.abs(c)
        return two_thirds
    return lambda e: np.copysign(np.abs(e) ** a, e)


class LevantObserver(Observer):
    """Order-k Levant differentiator: Estimate(q=z0, v=z1, rho=z2 - gu)."""

    Params = LevantParams

    def __init__(self, params: LevantParams, context):
        super().__init__(validated(params), context)
        k, n = params.order, context.n
        self.order, self.n = k, n
        L = per_coordinate(params.lipschitz, n, "lipschitz")
        lam = params.gains
        # row i: lambda_{k-i} L^(1/(k-i+1)), exponent (k-i)/(k-i+1); row k is the sign term.
        self._coef = np.array([lam[k - i] * L ** (1.0 / (k - i + 1)) for i in range(k + 1)])
        self.substeps = params.substeps
        tau = float(context.period) / params.substeps
        self._signed_power = [_signed_power((k - i) / (k - i + 1)) for i in range(k)]
        self._fractions = np.arange(1, params.substeps + 1) / params.substeps
        if params.discretisation == "taylor":
            step = chain_exponential(k, tau)              # exp(tau S): z_i + tau z_{i+1} + Taylor terms
            self._back = chain_exponential(k, -tau)       # refer the estimate back one sub-step
        else:
            step = np.eye(k + 1) + tau * np.eye(k + 1, k=1)   # Euler: z_i + tau z_{i+1}
            self._back = None
        # W = [z_0..z_k; g_0..g_k] with v_i = z_{i+1} - g_i (g_k the sign term): one sub-step
        # is z <- step z - tau g, a single product with M = [step, -tau I].
        self._M = np.hstack([step, -tau * np.eye(k + 1)])
        self._W = np.zeros((2 * (k + 1), n))
        self._y_prev = np.zeros(n)
        # Taylor terms of a held input on z0, z1 over one sub-step: tau^2/2 and tau.
        self._input = np.array([tau * tau / 2.0, tau]) if params.known_input else None

    def gains(self) -> dict[str, np.ndarray]:
        """``lambda_L`` (n, k+1): lambda_{k-i} L^(1/(k-i+1)) of each coordinate's term i."""
        return {"lambda_L": self._coef.T}

    @property
    def Z(self) -> np.ndarray:
        """The differentiator state z_0..z_k (one row each), one sub-step ahead of the sample."""
        return self._W[:self.order + 1]

    def reset(self, t0: float, y0: np.ndarray) -> Estimate:
        self._W[:] = 0.0
        self._W[0] = y0
        self._y_prev = np.array(y0, dtype=float)
        return Estimate(q=self._W[0].copy(), v=self._W[1].copy(), rho=self._W[2].copy())

    def update(self, t: float, y: np.ndarray, gu: np.ndarray) -> Estimate:
        k, W, M, coef, power = self.order, self._W, self._M, self._coef, self._signed_power
        y = np.asarray(y, dtype=float)
        samples = self._y_prev + self._fractions[:, None] * (y - self._y_prev)   # (substeps, n)
        drive = None if self._input is None else np.multiply.outer(self._input, gu)
        for ref in samples:                   # ref = v_{-1}, then v_0, v_1, ...
            for i in range(k):
                g = coef[i] * power[i](W[i] - ref)
                W[k + 1 + i] = g
                ref = W[i + 1] - g            # v_i = z_{i+1} - g_i
            W[2 * k + 1] = coef[k] * np.sign(W[k] - ref)
            W[:k + 1] = M @ W                 # z_i + tau v_i + the Taylor terms
            if drive is not None:
                W[:2] += drive
        self._y_prev = y
        Z = W[:k + 1]
        if drive is not None:
            Z = Z.copy()
            Z[:2] -= drive
        out = Z if self._back is None else self._back @ Z
        rho = out[2].copy() if drive is not None else out[2] - gu
        return Estimate(q=out[0].copy(), v=out[1].copy(), rho=rho)
