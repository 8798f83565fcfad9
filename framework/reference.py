"""Reference plugin interface: x*(t) and s(x*) of eq. (14)."""

from __future__ import annotations

from abc import ABC, abstractmethod

from .context import Context
from .types import ReferenceSample


class Reference(ABC):
    """A trajectory for every coordinate of the controller's robot, with its analytic
    velocity and acceleration (s(x*) in eq. 14)."""

    Params: type

    def __init__(self, params, context: Context):
        self.params = params
        self.context = context

    @abstractmethod
    def at(self, t: float) -> ReferenceSample:
        """The reference at time ``t``."""
