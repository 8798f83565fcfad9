"""The values that flow around the loop. Arrays are float64, in the robot's declared order."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .channels import JOINT_POSITIONS


@dataclass(slots=True)
class Measurement:
    """What a transport reads: its time and its sensor channels by name (core/channels.py);
    today the joint positions only (output feedback, eq. 12)."""

    t: float
    q: np.ndarray                          # the "joint_positions" channel: y = q
    # Simulation only: the true state, for estimation-error metrics. None on hardware.
    true_q: np.ndarray | None = None
    true_v: np.ndarray | None = None
    tip_forces: np.ndarray | None = None   # (k, 3) world-frame contact forces, if known
    tip_positions: np.ndarray | None = None   # (k, 3) world positions of the tips, if known
    # Channels beyond the joint positions, by name (e.g. an IMU's); None: there are none.
    sensors: dict[str, np.ndarray] | None = None

    @property
    def channels(self) -> dict[str, np.ndarray]:
        """Every sensor channel by name, ``joint_positions`` first; no ground truth."""
        return {JOINT_POSITIONS: self.q, **(self.sensors or {})}


@dataclass(slots=True)
class Estimate:
    """An observer's output: q-hat, v-hat and the lumped disturbance rho0-hat (eq. 12)."""

    q: np.ndarray
    v: np.ndarray
    rho: np.ndarray | None = None        # rho0-hat, the estimate of f + xi; None if not estimated
    # (q-hat, v-hat, rho0-hat) as one 3n array, when the observer holds them so (q, v and rho
    # are then views of it): lets a controller take eq. (13)'s error terms in one product.
    stacked: np.ndarray | None = None
    # The estimate at the time the command computed from it will act, Observer.lead_ticks
    # periods on (a known command delay); None when that is now.
    ahead: "Estimate | None" = None
    # The measured positions this estimate was corrected to (set by the tick), for a law that
    # transforms them itself (an observer of its own outputs, e.g. hzd_adrc).
    y: np.ndarray | None = None


@dataclass(slots=True)
class ReferenceSample:
    """x* = (q*, v*) and s(x*) = the reference acceleration (eq. 14), all coordinates."""

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    # (v*(t + T) - v*(t)) / T: the mean reference acceleration over the coming control period,
    # the exact feed-forward for a command held over it (set by ReferenceSchedule).
    a_hold: np.ndarray | None = None
    # (q*, v*, a_hold) as one 3n array, the counterpart of Estimate.stacked (ReferenceSchedule).
    stacked: np.ndarray | None = None
