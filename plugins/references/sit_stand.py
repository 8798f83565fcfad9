"""Sit-down / stand-up reference (paper section 9): x*(t) and s(x*) of eq. (14) for a squat.

Both legs move together along one minimum-jerk profile sigma(t) in [0, 1] (the quintic
10 x^3 - 15 x^4 + 6 x^5: zero velocity and acceleration at both ends, so x* is C2):
stand, descend, hold at the bottom, rise, stand. Hip flexion = hip * sigma, knee flexion =
depth * sigma, ankle dorsiflexion = the shank's forward lean (a foot, if mapped, stays flat).
On the planar biped the torso pitch alpha* leans the torso so that its centre of mass stays
above the tips, x0* keeps the tips at x = 0 and y0* keeps them on the ground (z = 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from biped_adrc.api import Context, Reference, ReferenceSample

from ._joint_mapping import resolve
from ._planar_legs import PlanarLegs, chain_extent


def minimum_jerk(x: float) -> tuple[float, float, float]:
    """The quintic rest-to-rest step on [0, 1] and its first two derivatives in x."""
    x = min(max(x, 0.0), 1.0)
    x2 = x * x
    return (x2 * x * (10.0 - 15.0 * x + 6.0 * x2), 30.0 * x2 * (1.0 - x) ** 2,
            60.0 * x * (1.0 - x) * (1.0 - 2.0 * x))


@dataclass(frozen=True)
class SitStandParams:
    period: float = field(default=4.0, metadata={
        "help": "one squat: descend, hold, rise, stand", "unit": "s"})
    depth: float = field(default=1.0, metadata={"help": "knee flexion at the bottom", "unit": "rad"})
    hip: float = field(default=0.7, metadata={"help": "hip flexion at the bottom", "unit": "rad"})
    hold: float = field(default=0.5, metadata={"help": "time held at the bottom", "unit": "s"})
    stand: float = field(default=0.5, metadata={"help": "time standing at the end of each squat", "unit": "s"})
    cycles: int = field(default=0, metadata={
        "help": "number of squats, then stand still (0 = repeat for ever)", "unit": ""})
    balance: bool = field(default=True, metadata={
        "help": "lean the torso (alpha*) to keep its centre of mass over the tips; planar biped base only",
        "unit": ""})
    mapping: tuple[str, ...] = field(default=(), metadata={
        "help": 'robot joints to signals, "COORD=signal:sign" (signal hip_L, hip_R, knee_L, knee_R, '
                'ankle_L, ankle_R); empty = the default of a known robot', "unit": ""})

    @property
    def move_time(self) -> float:
        """Duration of the descent (and of the rise)."""
        return 0.5 * (self.period - self.hold - self.stand)

    def validate(self):
        for name in ("period", "depth", "hip", "hold", "stand"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"key '{name}' must be finite, got {getattr(self, name)}")
        if self.hold < 0.0 or self.stand < 0.0:
            raise ValueError(f"hold = {self.hold} and stand = {self.stand} must be >= 0 s")
        if self.move_time <= 0.0:
            raise ValueError(f"key 'period' = {self.period} s leaves no time to move after hold + stand = "
                             f"{self.hold + self.stand} s")
        if self.cycles < 0:
            raise ValueError(f"key 'cycles' must be >= 0, got {self.cycles}")


class SitStandReference(Reference):
    """Squat down and stand up, both legs together, with analytic v* and s(x*) (eq. 14)."""

    Params = SitStandParams

    def __init__(self, params: SitStandParams, context: Context):
        super().__init__(params, context)
        robot = context.nominal
        self.n = robot.n
        self.cycle = params.period
        jm = resolve(robot, params.mapping, "sit_stand")
        # (joint kind, coordinate) -> sign: one product lays the hip/knee/ankle values out.
        self._layout = np.zeros((3, self.n))
        self._layout[jm.kind, jm.index] = jm.sign
        self._legs = PlanarLegs(robot) if PlanarLegs.applies(robot) else None

    def profile(self, t: float) -> tuple[float, float, float]:
        """sigma(t) in [0, 1] (0 standing, 1 at the bottom) and its time derivatives."""
        p = self.params
        if t < 0.0 or (p.cycles and t >= p.cycles * p.period):
            return 0.0, 0.0, 0.0
        tau, move = t % p.period, p.move_time
        if tau < move:
            s, s_d, s_dd = minimum_jerk(tau / move)
            return s, s_d / move, s_dd / move ** 2
        if tau < move + p.hold:
            return 1.0, 0.0, 0.0
        s, s_d, s_dd = minimum_jerk((tau - move - p.hold) / move)
        return 1.0 - s, -s_d / move, -s_dd / move ** 2

    def at(self, t: float) -> ReferenceSample:
        p = self.params
        s, s_d, s_dd = self.profile(t)
        hip, knee = (p.hip * s, p.hip * s_d, p.hip * s_dd), (p.depth * s, p.depth * s_d, p.depth * s_dd)
        alpha = self._torso_pitch(hip, knee) if (p.balance and self._legs) else (0.0, 0.0, 0.0)
        # Foot flat: dorsiflexion = forward lean of the shank = knee - hip + alpha.
        ankle = tuple(k - h + a for h, k, a in zip(hip, knee, alpha))
        # rows: q, v, a; columns: hip, knee, ankle
        qva = np.array((hip, knee, ankle)).T @ self._layout
        if self._legs is not None:
            self._base(qva, alpha, hip, knee)
        return ReferenceSample(qva[0], qva[1], qva[2])

    def _torso_pitch(self, hip, knee) -> tuple[float, float, float]:
        """alpha with the torso centre above the tip: tan(alpha) = A / B, where A and B are
        the forward and down extents of the hip-to-tip chain (torso included) at alpha = 0."""
        phi = (0.0, hip[0], hip[0] - knee[0])
        phi_d = (0.0, hip[1], hip[1] - knee[1])
        phi_dd = (0.0, hip[2], hip[2] - knee[2])
        A, B, A_d, B_d, A_dd, B_dd = chain_extent(self._legs.lengths[0], phi, phi_d, phi_dd)
        norm = A * A + B * B
        alpha_d = (B * A_d - A * B_d) / norm
        alpha_dd = (B * A_dd - A * B_dd) / norm - 2.0 * alpha_d * (A * A_d + B * B_d) / norm
        return math.atan2(A, B), alpha_d, alpha_dd

    def _base(self, qva: np.ndarray, alpha, hip, knee) -> None:
        """x0* = minus the tip's forward extent (tips stay at x = 0), y0* = its down extent
        (tips on the ground). Both legs carry the same angles; the left one is used."""
        legs = self._legs
        f, d, f_d, d_d, f_dd, d_dd = legs.extents(0, alpha[0], hip[0], knee[0],
                                                  (alpha[1], hip[1], knee[1]), (alpha[2], hip[2], knee[2]))
        qva[:, legs.forward_index] = -f, -f_d, -f_dd
        qva[:, legs.height_index] = d, d_d, d_dd
        qva[:, legs.pitch_index] = alpha
