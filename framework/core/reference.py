"""Reference plugin interface: x*(t) and s(x*) of eq. (14)."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from .context import Context
from .types import ReferenceSample


class Reference(ABC):
    """A trajectory for every coordinate of the controller's robot, with its analytic
    velocity and acceleration (s(x*) in eq. 14)."""

    Params: type
    cycle: float | None = None       # the duration of one cycle of a periodic reference, s

    def __init__(self, params, context: Context):
        self.params = params
        self.context = context

    @abstractmethod
    def at(self, t: float) -> ReferenceSample:
        """The reference at time ``t``."""

    def sample(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q*, v*, s(x*)) at each of ``times``, arrays of shape (len(times), n). The loop asks
        for its schedule a block at a time (ReferenceSchedule); this default calls at() for
        each time, a reference that can evaluate many at once overrides it."""
        samples = [self.at(float(t)) for t in times]
        return tuple(np.array([getattr(x, f) for x in samples]) for f in ("q", "v", "a"))


class PhaseReference(Reference):
    """A reference of the robot's state rather than of time: the loop asks ``at_state`` every
    tick with the estimate (virtual constraints on a measured phase, hybrid zero dynamics).
    ``at(t)`` is its nominal motion in time (an initial state, a review's ghost)."""

    def reset(self) -> None:
        """Forget what earlier ticks told (a run starts)."""

    @abstractmethod
    def at_state(self, t: float, q: np.ndarray, v: np.ndarray) -> ReferenceSample:
        """The reference at time ``t`` for the estimated state (q, v)."""

    def initial_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q0, v0) on the nominal motion at t = 0."""
        r = self.at(0.0)
        return r.q.copy(), r.v.copy()
