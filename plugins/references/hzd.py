"""Hybrid-zero-dynamics reference: the virtual constraints of a gait file (``biped-adrc gait
design``), evaluated at the estimated state, not at a time.

Each tick the phase theta = c . q of the stance leg gives the joints' desired values
h_d(theta) and their rates h_d'(theta) theta' (framework/hzd/gait.py); the reference sample
is the estimate with its four joints replaced by those, so the loop's tracking error is the
outputs' y = h(q). The stance leg changes when the swing foot comes down past mid-step
(its height above the stance foot, from the nominal model's kinematics at the estimate,
below ``touchdown_height`` with s >= ``touchdown_phase``), or when the phase reaches the
step's end (s = 1: where the gait puts the impact, should the foot's height be read too high,
e.g. through encoder noise or a sunk stance foot): the legs swap roles as in the gait's impact
map. ``at(t)`` is the designed orbit in time: the initial state and the
review's ghost.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from biped_adrc.api import ConfigError, Context, ReferenceSample
from biped_adrc.hzd import Gait, HZDReference, PinnedStance, VirtualConstraints  # beyond the API: framework/hzd's gaits
from biped_adrc.hzd.gait import resolve_gait  # beyond the API: a gait file by name or path
from biped_adrc.hzd.orbit import OrbitInTime, periodic_orbit  # beyond the API: the gait's orbit in time


@dataclass(frozen=True)
class HZDParams:
    gait: str = field(default="planar_walk", metadata={
        "help": "gait file (biped-adrc gait design --out FILE), or a shipped gait's name", "unit": ""})
    touchdown_height: float = field(default=0.0, metadata={
        "help": "swing foot this close above the stance foot (or lower) is a touchdown", "unit": "m"})
    touchdown_phase: float = field(default=0.6, metadata={
        "help": "... once the step is this far through (s = 0 .. 1)", "unit": ""})
    stance: str = field(default="L", metadata={"help": "the stance leg at t = 0: 'L' or 'R'", "unit": ""})

    def validate(self) -> None:
        if self.stance not in ("L", "R"):
            raise ValueError(f"key 'stance' = {self.stance!r} is not allowed; allowed: 'L', 'R'")
        if not (math.isfinite(self.touchdown_height) and self.touchdown_height >= 0):
            raise ValueError(f"key 'touchdown_height' must be a finite number >= 0, got {self.touchdown_height!r}")
        if not 0.0 <= self.touchdown_phase <= 1.0:
            raise ValueError(f"key 'touchdown_phase' must be in [0, 1], got {self.touchdown_phase!r}")


class HZDReferencePlugin(HZDReference):
    Params = HZDParams

    def __init__(self, params: HZDParams, context: Context):
        super().__init__(params, context)
        path = resolve_gait(params.gait, context.base_dir)
        self.gait = Gait.load(path)
        robot = context.nominal
        if robot.n != 7:
            raise ConfigError(f"the hzd reference is for the planar biped's 7 coordinates; this robot has {robot.n}",
                              "[reference] gait")
        self._vc = VirtualConstraints(self.gait, robot)
        self._pinned = PinnedStance(robot, self._vc)
        solution = periodic_orbit(self._pinned, self.gait)
        if not solution.exists:
            raise ConfigError(f"{path}: the gait has no periodic orbit on this robot (its zero dynamics stop "
                              "within the step)", "[reference] gait")
        self.orbit = OrbitInTime(solution, self._vc.relabel, robot.names.index("x0"))
        self.cycle = 2 * solution.step_time
        self._first = 0 if params.stance == "L" else 1
        self.reset()

    @property
    def constraints(self) -> VirtualConstraints:
        return self._vc

    @property
    def pinned(self) -> PinnedStance:
        return self._pinned

    @property
    def stance(self) -> int:
        return self._stance

    def reset(self) -> None:
        self._stance = self._first
        self.touchdowns = 0

    def at(self, t: float) -> ReferenceSample:
        q, v = self.orbit.at(t + (self.orbit.step_time if self._first else 0.0))
        return ReferenceSample(q, v, np.zeros_like(q))

    def at_state(self, t: float, q: np.ndarray, v: np.ndarray) -> ReferenceSample:
        vc, gait = self._vc, self.gait
        stance = self._stance
        s = gait.s_of(vc.phase(q, stance))
        if s >= self.params.touchdown_phase:
            tips = self.context.nominal.tip_positions(q)
            st, sw = vc.tips[stance], vc.tips[1 - stance]
            if s >= 1.0 or tips[sw, 2] - tips[st, 2] <= self.params.touchdown_height:
                stance = self._stance = 1 - stance
                self.touchdowns += 1
        c, out = vc.c[stance], vc.outputs[stance]
        hd, dhd, ddhd = gait.desired(float(c @ q), clip=True)
        theta_dot = float(c @ v)
        q_ref, v_ref, a_ref = q.copy(), v.copy(), np.zeros_like(q)
        q_ref[out], v_ref[out], a_ref[out] = hd, dhd * theta_dot, ddhd * theta_dot * theta_dot
        return ReferenceSample(q_ref, v_ref, a_ref, a_ref)
