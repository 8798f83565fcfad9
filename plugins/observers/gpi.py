"""The high-order extended state (GPI) observer of eq. (12), extension order p >= 0.

Per coordinate (declared order; the coordinates couple only through g(q)u), with
e = y - q-hat:

    q-hat'   = v-hat + h1 e
    v-hat'   = gu + rho0-hat + h2 e                       # eq. (12), first line
    rho_i'   = rho_{i+1} + l_i e,   i = 0 .. p-1           # eq. (12), second line, Phi of eq. (12)
    rho_p'   = l_p e

rho0..rho_p is the integrator-chain model (eqs. 10-11) of a degree-p polynomial
disturbance. The p+3 error poles are those of A_o - l c (``error_matrix``), l = [h1, h2,
l0..lp] obtained by Ackermann's formula on the dual pair (``observer_gains``).

Discretisations (the observer runs once per control period T):

- ``zoh`` (default): the sampled-data observer. The extended model (eqs. 5, 11) is
  discretised exactly with the command held over the period (it *is* held: ZOH), and a
  predictor-corrector observer on it takes the newest sample. Its error map
  (I - K c) Phi is given the poles exp(lambda_i T) of the continuous design, so it decays
  as eq. (12)'s error would, and a degree-p polynomial disturbance is estimated with no
  error at all. (Discretising the continuous observer with y held over the period instead
  leaves an error of order T times the velocity, growing with it: 0.37 in rho after 3 s
  of a constant disturbance of 0.7, at 40 rad/s and 5 ms.)
- ``rk4``: one classical Runge-Kutta step of the continuous observer (12), gu held and y
  linearly interpolated between the last two samples (the information a sampled observer
  has), like the plant's fixed-step RK4 in section 8. Its map is checked to be stable.

A known link delay (``delay_ticks``: the sample is that many periods old; ``command_delay_ticks``:
a command acts that many periods after it was written) is compensated as a Smith predictor
on the observer's own model: the observer runs on the old sample paired with the input that
acted then, and its estimate is carried forward to now through the extended model (eqs. 5,
10-11) with the inputs applied since -- exact for a degree-p polynomial disturbance. With a
command delay it is carried on to the time the command being computed will act
(``Estimate.ahead``, ``lead_ticks``), where the loop also takes the reference.
"""

from __future__ import annotations

import functools
from collections import deque
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from biped_adrc.api import (ConfigError, DesignError, Estimate, LinearObserverForm, Observer, bandwidth_poles, chain,
                            check_hurwitz, observer_gains)

from ._discrete import chain_exponential, per_coordinate, validated

# Section 8 prints H = [46 80 60 25 30 25 40]^T and L = 7.5 x [25 25 25 35 35 35 35]^T as
# 7-vectors for p = 2. Read per coordinate i: the position/velocity part of the error has a
# double pole at -H_i and the extended part (rho0, rho1, rho2) a triple pole at -L_i, i.e.
# the characteristic polynomial (s + H_i)^2 (s + L_i)^3. See paper_observer_poles.
PAPER_H = np.array([46, 80, 60, 25, 30, 25, 40], dtype=float)
PAPER_L = 7.5 * np.array([25, 25, 25, 35, 35, 35, 35], dtype=float)
PAPER_ORDER = 2

DISCRETISATIONS = ("zoh", "rk4")


def paper_observer_poles(i: int) -> list[float]:
    """The five error poles of coordinate i (declared order) under the paper preset."""
    return [-PAPER_H[i]] * 2 + [-PAPER_L[i]] * (PAPER_ORDER + 1)


def error_matrix(gains) -> np.ndarray:
    """The continuous error dynamics A_o - l c of one coordinate of eq. (12), for the
    injection gains l = [h1, h2, l0, ..., lp] (observer companion form: its
    characteristic polynomial is s^(p+3) + h1 s^(p+2) + ... + lp)."""
    l = np.asarray(gains, dtype=float)
    A, _, c = chain(len(l))
    return A - np.outer(l, c)


@dataclass(frozen=True)
class GPIParams:
    order: int = field(default=2, metadata={
        "help": "extension order p: rho0..rho_p model a degree-p polynomial disturbance (eqs. 10-12)"})
    bandwidth: float | tuple[float, ...] = field(default=40.0, metadata={
        "help": "all p+3 error poles at -bandwidth; one value or one per coordinate", "unit": "rad/s"})
    poles: tuple[float | str, ...] = field(default=(), metadata={
        "help": "explicit p+3 error poles for every coordinate (complex as '-30+10j'); overrides bandwidth",
        "unit": "rad/s"})
    gains: tuple[float, ...] | tuple[tuple[float, ...], ...] = field(default=(), metadata={
        "help": "explicit injection gains [h1, h2, l0..lp]: one list for every coordinate, or one list per coordinate"})
    preset: str = field(default="", metadata={
        "help": "'paper': the H and L of section 8, poles (s+H_i)^2 (s+L_i)^3 (needs p = 2, 7 coordinates)"})
    discretisation: str = field(default="zoh", metadata={
        "help": "'zoh': exact sampled-data observer (default); 'rk4': one RK4 step of eq. (12) per period"})
    delay_ticks: int = field(default=0, metadata={
        "help": "known age of each sample, in periods: the estimate is predicted forward over it (Smith predictor)"})
    ramp_s: float = field(default=0.0, metadata={
        "help": "bandwidth scheduling at start: the poles grow from ramp_from times their value to it over this time "
                "(0: off)", "unit": "s"})
    ramp_from: float = field(default=0.25, metadata={
        "help": "the poles' scale at the start of the ramp, in (0, 1]", "unit": ""})
    touchdown_hold_s: float = field(default=0.0, metadata={
        "help": "after a touchdown (a tip of the nominal model at the measured q coming down to touchdown_height), "
                "hold the extended states this long (0: off)", "unit": "s"})
    touchdown_height: float = field(default=0.005, metadata={
        "help": "height of a tip, world z, at and below which it counts as down", "unit": "m"})
    start_velocity: str = field(default="rest", metadata={
        "help": "v-hat at the start: 'rest' (zero), or 'scenario': the scenario's initial velocity, for a robot "
                "launched by a known motion (a gait's orbit)", "unit": ""})
    command_delay_ticks: int = field(default=0, metadata={
        "help": "known periods between writing a command and its acting: each sample is paired with the input "
                "that acted, and the law takes the state and reference of the time the command acts"})

    def validate(self) -> None:
        if isinstance(self.order, bool) or not isinstance(self.order, int) or not 0 <= self.order <= 6:
            raise ValueError(f"key 'order' must be an integer from 0 to 6, got {self.order!r}")
        if self.preset not in ("", "paper"):
            raise ValueError(f"key 'preset' = {self.preset!r} is not allowed; allowed: '', 'paper'")
        if self.discretisation not in DISCRETISATIONS:
            raise ValueError(f"key 'discretisation' = {self.discretisation!r} is not allowed; allowed: "
                             + ", ".join(map(repr, DISCRETISATIONS)))
        given = [k for k in ("preset", "poles", "gains") if getattr(self, k)]
        if len(given) > 1:
            raise ValueError(f"keys {' and '.join(repr(k) for k in given)} both fix the gains; give one")
        states = self.order + 3
        if self.poles and len(self.poles) != states:
            raise ValueError(f"key 'poles' needs p+3 = {states} values, got {len(self.poles)}")
        if self.gains:
            rows = self.gains if isinstance(self.gains[0], (tuple, list)) else [self.gains]
            bad = [len(r) for r in rows if len(r) != states]
            if bad:
                raise ValueError(f"key 'gains' needs lists of p+3 = {states} values [h1, h2, l0..lp], got {bad[0]}")
        if not np.all(np.asarray(self.bandwidth, dtype=float) > 0):
            raise ValueError(f"key 'bandwidth' must be positive, got {self.bandwidth}")
        if not (self.ramp_s >= 0.0 and np.isfinite(self.ramp_s)):
            raise ValueError(f"key 'ramp_s' must be >= 0 (0: no ramp), got {self.ramp_s}")
        if self.start_velocity not in ("rest", "scenario"):
            raise ValueError(f"key 'start_velocity' = {self.start_velocity!r} is not allowed; allowed: 'rest', 'scenario'")
        if not 0.0 < self.ramp_from <= 1.0:
            raise ValueError(f"key 'ramp_from' must be in (0, 1], got {self.ramp_from}")
        if not (self.touchdown_hold_s >= 0.0 and np.isfinite(self.touchdown_hold_s)):
            raise ValueError(f"key 'touchdown_hold_s' must be >= 0 (0: off), got {self.touchdown_hold_s}")
        for key in ("delay_ticks", "command_delay_ticks"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 100:
                raise ValueError(f"key '{key}' must be an integer from 0 to 100, got {value!r}")


def _pole(p) -> complex:
    try:
        return complex(p.replace(" ", "")) if isinstance(p, str) else complex(p)
    except ValueError:
        raise ConfigError(f"key 'poles': {p!r} is not a number such as -40 or '-30+10j'", "[observer]") from None


def gain_matrix(params: GPIParams, n: int) -> np.ndarray:
    """(n, p+3) injection gains [h1, h2, l0..lp] per coordinate, from the preset, the
    explicit gains, the poles or the bandwidth (in that order of precedence)."""
    states = params.order + 3
    if params.preset == "paper":
        if n != 7:
            raise ConfigError(f"preset 'paper' is for the 7-coordinate biped, this robot has {n}", "[observer] preset")
        if params.order != PAPER_ORDER:
            raise ConfigError(f"preset 'paper' is for order p = {PAPER_ORDER}, got {params.order}", "[observer] preset")
        return np.array([observer_gains(paper_observer_poles(i)) for i in range(n)])
    if params.gains:
        G = np.array(params.gains, dtype=float)
        if G.ndim == 1:
            G = np.tile(G, (n, 1))
        if G.shape != (n, states):
            raise ConfigError(f"key 'gains' needs one list or {n} lists (one per coordinate) of {states} values, "
                              f"got shape {G.shape}", "[observer]")
        return G
    if params.poles:
        return np.tile(observer_gains([_pole(p) for p in params.poles]), (n, 1))
    w = per_coordinate(params.bandwidth, n, "bandwidth")
    return np.array([observer_gains(bandwidth_poles(wi, states)) for wi in w])


def designed_poles(params: GPIParams, n: int, gains: np.ndarray) -> np.ndarray:
    """(n, p+3) the error poles each coordinate's gains were designed for: the preset's, the
    explicit poles or -bandwidth (exactly as given); for explicit gains, their eigenvalues."""
    states = params.order + 3
    if params.preset == "paper":
        return np.array([paper_observer_poles(i) for i in range(n)], dtype=float)
    if params.gains:
        return np.array([np.linalg.eigvals(error_matrix(l)) for l in gains])
    if params.poles:
        return np.tile(np.array([_pole(p) for p in params.poles]), (n, 1))
    return np.array([bandwidth_poles(wi, states) for wi in per_coordinate(params.bandwidth, n, "bandwidth")])


def _augmented_expm(A: np.ndarray, B: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH discretisation of x' = A x + B w, w held: (exp(A T), int_0^T exp(A s) ds B)."""
    k, m = A.shape[0], B.shape[1]
    M = np.zeros((k + m, k + m))
    M[:k, :k], M[:k, k:] = A, B
    E = scipy.linalg.expm(M * T)
    return E[:k, :k], E[:k, k:]


def sampled_design(gains, T: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ``zoh`` observer of one coordinate: x_k = F x_{k-1} + g_y y_k + g_u gu_k, with
    error map F = (I - K c) Phi whose characteristic polynomial is that of exp((A_o - l c) T).

    Worked in the time scale of the period (state j scaled by T^j) where every matrix is of
    order one, so Ackermann's formula stays well conditioned for high orders and bandwidths.
    """
    l = np.asarray(gains, dtype=float)
    N = len(l)
    S = T ** np.arange(N)                         # x_scaled = S * x, time in periods
    A, _, c = chain(N)
    b = np.zeros(N)
    b[1] = 1.0                                    # gu enters v-hat' (eq. 12)
    Phi, Gam = _augmented_expm(A, (b * S * T)[:, None], 1.0)
    wanted = np.poly(scipy.linalg.expm(error_matrix(l * S * T))).real  # char. poly of exp((A_o - l c) T)
    r = c @ Phi                                   # the corrector sees y_k - c Phi x_{k-1}
    O = np.vstack([r @ np.linalg.matrix_power(Phi, i) for i in range(N)])
    nu = sum(a * np.linalg.matrix_power(Phi, N - i) for i, a in enumerate(wanted))
    K = nu @ np.linalg.solve(O, np.eye(N)[:, -1])   # Ackermann on the dual pair (Phi, r)
    IKc = np.eye(N) - np.outer(K, c)
    F = (IKc @ Phi) * np.outer(1.0 / S, S)        # back to physical units
    return F, K / S, (IKc @ Gam[:, 0]) / S


@functools.lru_cache(maxsize=512)
def _sampled_design_of(gains: tuple[float, ...], T: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """sampled_design, once per gains and period in a process: a sweep's runs share it (its
    matrix exponentials were a third of a 7-s run's cost)."""
    return sampled_design(gains, T)


def rk4_design(gains, T: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The ``rk4`` observer of one coordinate: one RK4 step of eq. (12) with gu held and y
    linear from y_{k-1} to y_k: x_k = F x_{k-1} + g_yp y_{k-1} + g_y y_k + g_u gu_k."""
    l = np.asarray(gains, dtype=float)
    N = len(l)
    E = error_matrix(l)
    b = np.zeros(N)
    b[1] = 1.0
    # Every stage state and slope is a linear map of [x_{k-1}, y_{k-1}, y_k, gu]: N x (N+3).
    Z = np.hstack([np.eye(N), np.zeros((N, 3))])

    def slope(X, s):   # s = the stage's fraction of the period, where y = (1-s) y_{k-1} + s y_k
        inputs = np.zeros((N, N + 3))
        inputs[:, N:] = np.column_stack([(1.0 - s) * l, s * l, b])
        return E @ X + inputs

    k1 = slope(Z, 0.0)
    k2 = slope(Z + 0.5 * T * k1, 0.5)
    k3 = slope(Z + 0.5 * T * k2, 0.5)
    k4 = slope(Z + T * k3, 1.0)
    step = Z + T / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return step[:, :N], step[:, N], step[:, N + 1], step[:, N + 2]


class GPIObserver(Observer):
    """eq. (12): x-hat = (q-hat, v-hat) and rho-hat = (rho0 .. rho_p) for every coordinate,
    from positions and the applied g(q)u. ``rho`` of the estimate is rho0-hat (eq. 13).

    Attributes: ``gains_per_coordinate`` (n, p+3) continuous gains [h1, h2, l0..lp];
    ``error_poles`` (n, p+3) eigenvalues of A_o - l c; ``error_transition`` (n, p+3, p+3)
    the discrete error map of each coordinate over one period. ``gains()`` declares them as
    H, L and the designed poles; ``gains_table`` takes a tuner's H and L.
    """

    Params = GPIParams

    def __init__(self, params: GPIParams, context):
        super().__init__(validated(params), context)
        n, T = context.n, float(context.period)
        N = params.order + 3
        self.n, self.states = n, N
        self.gains_per_coordinate = gain_matrix(params, n)
        names = context.nominal.names
        self.error_poles = np.array([
            check_hurwitz(error_matrix(l), f"observer error dynamics A_o - l c of '{names[i]}'")
            for i, l in enumerate(self.gains_per_coordinate)])
        self._M, self.error_transition = M, _ = self._stacked_map(self.gains_per_coordinate, T)
        Nn = N * n
        # Bandwidth scheduling at start: tick j of the first ramp_s has every pole scaled by
        # f_j = ramp_from^(1 - j T / ramp_s), i.e. the gains l_i f_j^i (the coefficients of
        # the scaled characteristic polynomial), so that the estimate's peaking is smaller.
        ticks = int(np.ceil(params.ramp_s / T - 1e-9)) if params.ramp_s else 0
        powers = np.arange(1, N + 1)
        self._ramp = [self._stacked_map(self.gains_per_coordinate * params.ramp_from ** ((1.0 - j * T / params.ramp_s) * powers),
                                        T)[0] for j in range(1, ticks)]
        self._ramp_tick = 0
        # Touchdowns seen in the measurement: the nominal model's tip heights at y.
        self._hold_ticks = int(round(params.touchdown_hold_s / T))
        self._hold_left, self._held, self._down = 0, None, None
        self._w = np.zeros(Nn + 3 * n)       # [x-hat; y_{k-1}; y_k; gu]
        # The pieces of w and of x-hat, as slices made once (the update runs every tick).
        self._x_part, self._yp_part = slice(0, Nn), slice(Nn, Nn + n)
        self._y_part, self._gu_part = slice(Nn + n, Nn + 2 * n), slice(Nn + 2 * n, Nn + 3 * n)
        self._q_part, self._v_part, self._rho_part = slice(0, n), slice(n, 2 * n), slice(2 * n, 3 * n)
        self._stacked_part = slice(0, 3 * n)
        # The zoh observer takes only the newest sample: its y_{k-1} columns are zero.
        self._uses_previous = bool(np.any(M[:, self._yp_part]))
        # Views of w, written through with [...] (cheaper than slice assignment every tick).
        w = self._w
        self._w_x, self._w_yp, self._w_y, self._w_gu = w[self._x_part], w[self._yp_part], w[self._y_part], w[self._gu_part]
        # The delay compensation: the inputs of the last d + c + 1 ticks, and the model that
        # carries a state one period forward under a held input (eqs. 5, 10-11, exactly).
        self._ahead, self._lag = params.delay_ticks, params.delay_ticks + params.command_delay_ticks
        self.lead_ticks = params.command_delay_ticks
        self._inputs = deque(maxlen=self._lag + 1)
        self._Phi = chain_exponential(N - 1, T)
        self._Gam = np.zeros(N)
        self._Gam[:2] = 0.5 * T * T, T

    def gains(self) -> dict[str, np.ndarray]:
        G = self.gains_per_coordinate
        return {"H": G[:, :2], "L": G[:, 2:], "poles": designed_poles(self.params, self.n, G)}

    @classmethod
    def gains_table(cls, gains: dict[str, np.ndarray]) -> dict:
        """``order`` and ``gains`` [h1, h2, l0..lp] per coordinate, from a tuner's H and L."""
        H, L = (np.asarray(gains[k], dtype=float) for k in ("H", "L"))
        return {"order": L.shape[1] - 1, "gains": [np.r_[h, l].tolist() for h, l in zip(H, L)]}

    def _stacked_map(self, gains: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray]:
        """The one-product update x_k = M [x_{k-1}; y_{k-1}; y_k; gu] of every coordinate for
        injection gains ``gains`` (n, p+3), and each coordinate's error map (n, N, N)."""
        n, N, names = self.n, self.states, self.context.nominal.names
        blocks = []
        for i, l in enumerate(gains):
            if self.params.discretisation == "zoh":
                F, gy, gu = _sampled_design_of(tuple(l.tolist()), T)
                gyp = np.zeros(N)
            else:
                F, gyp, gy, gu = rk4_design(l, T)
                radius = np.max(np.abs(np.linalg.eigvals(F)))
                if radius >= 1.0:
                    eig = np.linalg.eigvals(F)
                    shown = ", ".join(f"{z.real:.4g}{z.imag:+.4g}j" for z in sorted(eig, key=lambda z: -abs(z))[:4])
                    raise DesignError(f"rk4 observer map of '{names[i]}' is unstable at T = {T:g} s "
                                      f"(spectral radius {radius:.4g} >= 1): eigenvalues {shown}; "
                                      "lower the observer poles or use discretisation 'zoh'")
            blocks.append((F, gyp, gy, gu))
        # state-major layout, as eq. (12) stacks it: [q-hat; v-hat; rho0; ...; rho_p], each n long.
        transitions = np.array([blk[0] for blk in blocks])    # (n, N, N) per coordinate
        Nn = N * n
        M = np.zeros((Nn, Nn + 3 * n))
        idx = np.arange(n)
        for r in range(N):
            for c in range(N):
                M[r * n + idx, c * n + idx] = transitions[:, r, c]
            for j in range(3):   # inputs y_{k-1}, y_k, gu
                M[r * n + idx, Nn + j * n + idx] = [blk[1 + j][r] for blk in blocks]
        return M, transitions

    def _touchdown(self, y: np.ndarray, x: np.ndarray) -> None:
        """A tip coming down holds the extended states (x[2n:]) at their values of that tick
        for touchdown_hold_s: the impulse of the impact is not taken for a disturbance to
        cancel (the contact-aware extended state)."""
        down = self.context.nominal.tip_positions(y)[:, 2] <= self.params.touchdown_height
        if np.any(down & ~self._down):
            self._hold_left, self._held = self._hold_ticks, x[2 * self.n:].copy()
        self._down = down
        if self._hold_left:
            x[2 * self.n:] = self._held
            self._hold_left -= 1

    def _carried(self, x: np.ndarray) -> Estimate:
        """The observer's state at the sample's time carried to now, and on to the time the
        command written now acts, with the inputs that act in between (the oldest first)."""
        X = x.reshape(self.states, self.n)
        inputs = list(self._inputs)
        for i in range(self._lag):
            if i == self._ahead:
                now = self._estimate(X.reshape(-1))
            X = self._Phi @ X + np.outer(self._Gam, inputs[i + 1])
        if self._ahead == self._lag:
            return self._estimate(X.reshape(-1))
        now.ahead = self._estimate(X.reshape(-1))
        return now

    def _estimate(self, x: np.ndarray) -> Estimate:
        return Estimate(x[self._q_part], x[self._v_part], x[self._rho_part], x[self._stacked_part])

    def reset(self, t0: float, y0: np.ndarray) -> Estimate:
        w = self._w
        w[:] = 0.0
        w[self._q_part] = y0
        w[self._yp_part] = y0
        if self.params.start_velocity == "scenario":
            w[self._v_part] = self.context.extras["v0"]
        self._inputs.extend([np.zeros(self.n)] * (self._lag + 1))   # nothing acted before the start
        self._ramp_tick, self._hold_left = 0, 0
        if self._hold_ticks:
            self._down = self.context.nominal.tip_positions(y0)[:, 2] <= self.params.touchdown_height
        est = self._estimate(w[self._x_part].copy())
        if self.lead_ticks:                  # at rest, with nothing acting: the same then as now
            est.ahead = self._estimate(w[self._x_part].copy())
        return est

    def linear_form(self) -> LinearObserverForm | None:
        """The update as one product on w (the compiled tick), where it is one: no start ramp,
        touchdown hold or delay."""
        if len(self._ramp) or self._hold_ticks or self._lag or self.lead_ticks:
            return None
        return LinearObserverForm(self._M, self._w, self._y_part, self._yp_part if self._uses_previous else None,
                                  self._gu_part, self._x_part.stop)

    def update(self, t: float, y: np.ndarray, gu: np.ndarray) -> Estimate:
        self._w_y[...] = y
        if self._lag:
            self._inputs.append(np.array(gu))
            gu = self._inputs[0]          # the input that acted over the period the sample ends
        self._w_gu[...] = gu
        if self._ramp_tick < len(self._ramp):
            x = self._ramp[self._ramp_tick].dot(self._w)
            self._ramp_tick += 1
        else:
            x = self._M.dot(self._w)
        if self._hold_ticks:
            self._touchdown(y, x)
        self._w_x[...] = x
        if self._uses_previous:
            self._w_yp[...] = y
        if self._lag:
            return self._carried(x)
        return Estimate(x[self._q_part], x[self._v_part], x[self._rho_part], x[self._stacked_part])
