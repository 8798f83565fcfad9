"""ADRC output-feedback law, eq. (13):  u = g(x_a)^-1 [ -K^T sigma - rho0-hat + s(x*) ],
sigma = x-hat - x*, with K from Ackermann's formula (eq. 15) for the desired poles.

Works with any observer: when the observer supplies no disturbance estimate (e.g. the
super-twisting differentiator) rho0-hat = 0 and this is a computed-torque PD on the
estimated state.

Optionally the rho0-hat that eq. (13) cancels is limited in magnitude and in rate (off by
default). A high-gain observer's estimates peak in a transient (at start, at an impact);
saturating them outside the set the true signal lives in keeps the peak out of the command
(Esfandiari & Khalil 1992; Khalil & Praly 2014, section 3), and a rate limit keeps an
impulse seen by the extended state from being cancelled at once.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from biped_adrc.api import ConfigError, Controller, StackedLawForm, bandwidth_poles, check_hurwitz, controller_gains

# Section 8 prints K = 6 x [15 15 15 25 25 25 25]. Read as the proportional gain of each
# coordinate with a critically damped derivative gain (k_d = 2 sqrt(k_p)): closed-loop poles
# at -sqrt(K_i), i.e. 9.5 rad/s for the base and 12.2 rad/s for the joints. See docs/paper-gains.md.
PAPER_K = 6.0 * np.array([15, 15, 15, 25, 25, 25, 25], dtype=float)


@dataclass(frozen=True)
class ADRCParams:
    bandwidth: float = field(default=20.0, metadata={"help": "closed-loop poles at -bandwidth (double)", "unit": "rad/s"})
    poles: tuple[float, ...] = field(default=(), metadata={"help": "explicit pair of poles; overrides bandwidth", "unit": "rad/s"})
    gains: tuple[float, ...] = field(default=(), metadata={"help": "explicit [k_p, k_d] for every coordinate"})
    preset: str = field(default="", metadata={"help": "'paper': the gains printed in section 8 (see docs)"})
    cancel_disturbance: bool = field(default=True, metadata={"help": "subtract rho0-hat (false: plain output-feedback PD)"})
    feedforward: str = field(default="hold", metadata={
        "help": "'hold': s(x*) averaged over the coming period (exact for a held command); 'sample': s(x*(t_k))"})
    rho_limit: float = field(default=0.0, metadata={
        "help": "|rho0-hat| cancelled at most this (0: no limit)", "unit": "m/s^2 or rad/s^2"})
    rho_rate_limit: float = field(default=0.0, metadata={
        "help": "rho0-hat cancelled changes at most this fast (0: no limit)", "unit": "m/s^3 or rad/s^3"})

    def validate(self) -> None:
        if self.preset not in ("", "paper"):
            raise ValueError(f"key 'preset' = {self.preset!r} is not allowed; allowed: '', 'paper'")
        if self.poles and len(self.poles) != 2:
            raise ValueError(f"key 'poles' needs 2 values, got {len(self.poles)}")
        if self.gains and len(self.gains) != 2:
            raise ValueError(f"key 'gains' needs 2 values [k_p, k_d], got {len(self.gains)}")
        if not self.bandwidth > 0:
            raise ValueError(f"key 'bandwidth' must be positive, got {self.bandwidth}")
        if self.feedforward not in ("hold", "sample"):
            raise ValueError(f"key 'feedforward' = {self.feedforward!r} is not allowed; allowed: 'hold', 'sample'")
        for key in ("rho_limit", "rho_rate_limit"):
            if not getattr(self, key) >= 0.0:
                raise ValueError(f"key '{key}' must be >= 0 (0: no limit), got {getattr(self, key)}")


def feedforward(ref, kind: str) -> np.ndarray:
    """s(x*) for a command held over one control period (see ReferenceSample.a_hold)."""
    return ref.a_hold if kind == "hold" and ref.a_hold is not None else ref.a


def designed_poles(params: ADRCParams, K: np.ndarray) -> np.ndarray:
    """(n, 2) the closed-loop poles each coordinate's [k_p, k_d] were designed for: -bandwidth
    or the explicit poles exactly as given; for the preset or explicit gains, the roots of
    s^2 + k_d s + k_p."""
    if params.preset or params.gains:
        return np.array([np.roots([1.0, kd, kp]) for kp, kd in K])
    return np.tile(np.array(params.poles or bandwidth_poles(params.bandwidth, 2), dtype=float), (len(K), 1))


def controller_gain_matrix(params: ADRCParams, n: int) -> np.ndarray:
    """(n, 2) array of [k_p, k_d] per coordinate (declared order)."""
    if params.preset == "paper":
        if n != 7:
            raise ConfigError(f"preset 'paper' is for the 7-coordinate biped, this robot has {n}", "[controller] preset")
        return np.column_stack([PAPER_K, 2.0 * np.sqrt(PAPER_K)])
    if params.gains:
        k = np.asarray(params.gains, float)
    else:
        k = controller_gains(params.poles or bandwidth_poles(params.bandwidth, 2))  # [k_p, k_d]
    check_hurwitz(np.array([[0.0, 1.0], [-k[0], -k[1]]]), "the controller's error dynamics A - B K")
    return np.tile(k, (n, 1))


class ADRCController(Controller):
    """eq. (13) on the actuated coordinates."""

    Params = ADRCParams

    def __init__(self, params: ADRCParams, context):
        super().__init__(params, context)
        K = controller_gain_matrix(params, context.n)[context.actuated]
        self.kp, self.kd = K[:, 0].copy(), K[:, 1].copy()
        self.poles = designed_poles(params, K)
        self.act = context.actuated
        # All coordinates actuated (the paper's g in R^{n x n}): no selection needed.
        self._all = bool(len(self.act) == context.n and np.all(self.act == np.arange(context.n)))
        self._hold = params.feedforward == "hold"
        self._cancel = params.cancel_disturbance
        # eq. (13) as one product on stacked vectors: nu = E [(q^, v^, rho^) - (q*, v*, s(x*))]
        # with E = [-K_p, -K_d, -I] on the actuated rows (-K^T sigma - rho0^ + s(x*)).
        n, m = context.n, len(self.act)
        rows = np.arange(m)
        self._E = np.zeros((m, 3 * n))
        self._E[rows, self.act], self._E[rows, n + self.act], self._E[rows, 2 * n + self.act] = -self.kp, -self.kd, -1.0
        self._limit, self._step = params.rho_limit, params.rho_rate_limit * float(context.period)
        self._limits = bool(self._limit or self._step)
        self._stacked = self._hold and self._cancel and not self._limits
        self._rho_prev = None

    def reset(self) -> None:
        self._rho_prev = None

    def gains(self) -> dict[str, np.ndarray]:
        return {"K": np.column_stack([self.kp, self.kd]), "poles": self.poles}

    @classmethod
    def gains_table(cls, gains: dict[str, np.ndarray]) -> dict:
        """``gains`` [k_p, k_d], from a tuner's K: one pair for every coordinate."""
        K = np.asarray(gains["K"], dtype=float)
        if not np.allclose(K, K[0]):
            raise ConfigError("the controller gains differ between coordinates; the adrc plugin takes one [k_p, k_d]")
        return {"gains": K[0].tolist()}

    def linear_form(self) -> StackedLawForm | None:
        """eq. (13) as its one stacked product (the compiled tick), where it is that: the hold
        feed-forward, rho0-hat cancelled and not limited."""
        return StackedLawForm(self._E) if self._stacked else None

    def _limited(self, rho: np.ndarray) -> np.ndarray:
        """rho0-hat within +-rho_limit and moving at most rho_rate_limit T a period."""
        if self._limit:
            rho = np.clip(rho, -self._limit, self._limit)
        if self._step:
            if self._rho_prev is not None:
                rho = self._rho_prev + np.clip(rho - self._rho_prev, -self._step, self._step)
            self._rho_prev = rho
        return rho

    def compute(self, t, estimate, ref, g_inv):
        if self._stacked and estimate.stacked is not None and ref.stacked is not None:
            return g_inv.dot(self._E.dot(estimate.stacked - ref.stacked))
        ff = ref.a_hold if self._hold and ref.a_hold is not None else ref.a     # feedforward()
        q, v, rho = estimate.q, estimate.v, estimate.rho
        q_ref, v_ref = ref.q, ref.v
        if not self._all:
            a = self.act
            ff, q, v, q_ref, v_ref = ff[a], q[a], v[a], q_ref[a], v_ref[a]
            rho = None if rho is None else rho[a]
        nu = ff - self.kp * (q - q_ref) - self.kd * (v - v_ref)
        if rho is not None and self._cancel:
            nu = nu - (self._limited(rho) if self._limits else rho)
        return g_inv.dot(nu)
