"""Gao's linear extended state observer (LESO) with bandwidth-parameterised gains.

Gao, "Scaling and bandwidth-parameterization based controller tuning", ACC 2003. Per
coordinate the state is extended by the lumped disturbance f (everything in q'' that the
input does not explain), z = [q-hat, v-hat, f-hat], and with e = y - q-hat:

    q-hat' = v-hat + l1 e
    v-hat' = f-hat + gu + l2 e          # gu = g(q)u of the applied command, from the loop
    f-hat' = l3 e

The gains put every error pole at -w_o: s^3 + l1 s^2 + l2 s + l3 = (s + w_o)^3, so
l = [3 w_o, 3 w_o^2, w_o^3], one tuning knob per coordinate. This is the paper's eq. (12)
with extension order p = 0 (f-hat is rho0-hat), written out with nothing but biped_adrc.api.

The input gain is the loop's: gu is g(q)u with the scenario's nominal model, or b0 u with
``[nominal] input_gain = "constant"`` and ``b0`` (Gao's plain ADRC, no model at all).

Discretisations (the observer runs once per control period T):

- ``zoh`` (default): the current discrete ESO (Miklosovic, Radke & Gao, ACC 2006). The
  model is advanced exactly over the period with gu held (it is held), then corrected
  with the newest sample. Its gains [1 - b^3, 3 (1 - b)^2 (1 + b) / (2T), (1 - b)^3 / T^2],
  b = exp(-w_o T), give the error map the triple eigenvalue exp(-w_o T): the continuous
  poles, sampled. Stable at any w_o T.
- ``euler``: one forward-Euler step of the continuous observer above from the previous
  sample, the form most ADRC codes use. Its error map has the eigenvalue 1 - w_o T, so it
  is unstable for w_o T >= 2, and it lags one sample.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from biped_adrc.api import ConfigError, DesignError, Estimate, Observer

DISCRETISATIONS = ("zoh", "euler")


@dataclass(frozen=True)
class LinearESOParams:
    bandwidth: float | tuple[float, ...] = field(default=150.0, metadata={
        "help": "observer bandwidth w_o: all three error poles at -w_o, gains [3w_o, 3w_o^2, w_o^3]; "
                "one value or one per coordinate", "unit": "rad/s"})
    discretisation: str = field(default="zoh", metadata={
        "help": "'zoh': current discrete ESO, exact with gu held (default); 'euler': forward Euler, "
                "stable only for w_o T < 2"})

    def validate(self) -> None:
        if self.discretisation not in DISCRETISATIONS:
            raise ValueError(f"key 'discretisation' = {self.discretisation!r} is not allowed; allowed: "
                             + ", ".join(map(repr, DISCRETISATIONS)))
        w = np.atleast_1d(np.asarray(self.bandwidth, dtype=float))
        if not np.all(np.isfinite(w) & (w > 0)):
            raise ValueError(f"key 'bandwidth' must be positive, got {self.bandwidth}")


def continuous_gains(w_o: np.ndarray) -> np.ndarray:
    """(3, n) gains l = [3 w_o, 3 w_o^2, w_o^3]: the coefficients of (s + w_o)^3."""
    return np.array([3.0 * w_o, 3.0 * w_o ** 2, w_o ** 3])


def current_gains(w_o: np.ndarray, T: float) -> np.ndarray:
    """(3, n) corrector gains of the ``zoh`` observer: eig((I - K c) Phi) = exp(-w_o T), triple."""
    b = np.exp(-w_o * T)
    return np.array([1.0 - b ** 3, 1.5 * (1.0 - b) ** 2 * (1.0 + b) / T, (1.0 - b) ** 3 / T ** 2])


class LinearESO(Observer):
    """Gao's linear extended state observer: q-hat, v-hat and the lumped disturbance f-hat
    (``Estimate.rho``) of every coordinate, from positions and the applied g(q)u.

    Attributes: ``injection_gains`` (3, n) continuous gains l of each coordinate (columns);
    ``corrector_gains`` (3, n) the discrete gains actually used. ``gains()`` declares them as
    eq. (12)'s H = [l1, l2] and L = [l3] with the poles, so that ``biped-adrc tune`` designs for
    this observer (order p = 0) and ``--gains-out`` writes its bandwidth (``gains_table``).
    """

    Params = LinearESOParams

    def __init__(self, params: LinearESOParams, context):
        try:
            params.validate()          # also when built in code, not from a scenario table
        except ValueError as exc:
            raise ConfigError(str(exc), "[observer]") from None
        super().__init__(params, context)
        n, T = context.n, float(context.period)
        w = np.atleast_1d(np.asarray(params.bandwidth, dtype=float))
        if w.size == 1:
            w = np.full(n, w[0])
        if w.shape != (n,):
            raise ConfigError(f"key 'bandwidth' needs one value or {n} (one per coordinate), got {w.size}",
                              "[observer]")
        if params.discretisation == "euler" and np.max(w) * T >= 2.0:
            raise DesignError(f"forward-Euler LESO is unstable at w_o T = {np.max(w) * T:.3g} >= 2 "
                              f"(w_o = {np.max(w):g} rad/s, T = {T:g} s); lower the bandwidth or use "
                              "discretisation 'zoh'")
        self.T = T
        self.bandwidths = w
        self.injection_gains = continuous_gains(w)
        self.corrector_gains = current_gains(w, T) if params.discretisation == "zoh" else self.injection_gains
        self._z = np.zeros((3, n))        # rows q-hat, v-hat, f-hat
        self._y_prev = np.zeros(n)

    def gains(self) -> dict[str, np.ndarray]:
        l = self.injection_gains.T
        return {"H": l[:, :2], "L": l[:, 2:], "poles": -np.repeat(self.bandwidths[:, None], 3, axis=1)}

    @classmethod
    def gains_table(cls, gains: dict[str, np.ndarray]) -> dict:
        """``bandwidth`` from gains of the form [3 w, 3 w^2, w^3] (all poles at -w): the only
        gains this observer takes."""
        l = np.hstack([np.asarray(gains["H"], dtype=float), np.asarray(gains["L"], dtype=float)])
        if l.shape[1] != 3:
            raise ConfigError(f"the LESO has order p = 0 (three gains a coordinate), got {l.shape[1]}")
        w = l[:, 0] / 3.0
        if not np.allclose(l, continuous_gains(w).T, rtol=1e-9, atol=0.0):
            raise ConfigError("the LESO takes bandwidth-parameterised gains [3 w, 3 w^2, w^3] only "
                              "(all error poles at one -w)")
        return {"bandwidth": float(w[0]) if np.all(w == w[0]) else w.tolist()}

    def _estimate(self) -> Estimate:
        q, v, f = self._z.copy()
        return Estimate(q, v, f)

    def reset(self, t0: float, y0: np.ndarray) -> Estimate:
        self._z[:] = 0.0
        self._z[0] = y0
        self._y_prev[:] = y0
        return self._estimate()

    def update(self, t: float, y: np.ndarray, gu: np.ndarray) -> Estimate:
        q, v, f = self._z
        T = self.T
        if self.params.discretisation == "zoh":
            a = f + gu                                  # q'' over the period, held
            q_pred = q + T * v + 0.5 * T * T * a        # exact for a held q''
            v_pred = v + T * a
            e = y - q_pred                              # corrected with the newest sample
            k1, k2, k3 = self.corrector_gains
            self._z[0] = q_pred + k1 * e
            self._z[1] = v_pred + k2 * e
            self._z[2] = f + k3 * e
        else:
            e = self._y_prev - q                        # forward Euler from the previous sample
            l1, l2, l3 = self.injection_gains
            self._z[0] = q + T * (v + l1 * e)
            self._z[1] = v + T * (f + gu + l2 * e)
            self._z[2] = f + T * (l3 * e)
            self._y_prev[:] = y
        return self._estimate()

