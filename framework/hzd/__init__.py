"""Hybrid zero dynamics for the planar biped walking on its joints alone: virtual
constraints (gait.py), the pinned stance model (stance.py), the periodic orbit (orbit.py),
the gait designer (design.py) and the Poincare return map by simulation (poincare.py)."""

from __future__ import annotations

from abc import abstractmethod

from ..core.reference import PhaseReference
from .gait import Gait, VirtualConstraints
from .stance import PinnedStance


class HZDReference(PhaseReference):
    """A PhaseReference of virtual constraints: what the HZD controllers read every tick."""

    @property
    @abstractmethod
    def constraints(self) -> VirtualConstraints:
        """h(q) for either stance leg."""

    @property
    @abstractmethod
    def pinned(self) -> PinnedStance:
        """The nominal model in single support."""

    @property
    @abstractmethod
    def stance(self) -> int:
        """The stance leg now (0: L, 1: R), as the last at_state call found it."""


__all__ = ["Gait", "HZDReference", "PinnedStance", "VirtualConstraints"]
