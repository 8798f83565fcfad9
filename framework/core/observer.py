"""Observer plugin interface: positions in, (q-hat, v-hat, rho-hat) out (eq. 12)."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from .channels import JOINT_POSITIONS
from .context import Context
from .gains import gains_not_settable
from .linear_forms import LinearObserverForm
from .types import Estimate


class Observer(ABC):
    """Estimate velocities (and, for extended-state observers, the lumped disturbance)
    from position measurements only.

    Subclasses set ``Params`` to a frozen dataclass of their parameters and take
    ``(params, context)`` in ``__init__``.
    """

    Params: type
    #: Periods from a tick to the time the command written at it acts (a known command
    #: delay). An observer with lead_ticks > 0 gives Estimate.ahead, its estimate for then,
    #: and the loop computes the command from it and the reference of that tick.
    lead_ticks: int = 0
    #: The sensor channels it needs (framework/core/channels.py): a transport that lacks one
    #: is refused when the scenario is built. ``y`` is always the joint positions.
    needs: tuple[str, ...] = (JOINT_POSITIONS,)

    def __init__(self, params, context: Context):
        self.params = params
        self.context = context

    @abstractmethod
    def reset(self, t0: float, y0: np.ndarray) -> Estimate:
        """Start from the first measurement (velocity and disturbance estimates zero)."""

    def linear_form(self) -> LinearObserverForm | None:
        """This observer's ``update`` as a linear form the tick can run compiled (API 1.4,
        core/linear_forms.py); None (the default): run ``update``."""
        return None

    def sense(self, t: float, sensors: dict | None) -> None:
        """Given, before each ``reset``/``update``, the measurement's channels beyond the joint
        positions (``Measurement.sensors``), when ``needs`` names any."""

    @abstractmethod
    def update(self, t: float, y: np.ndarray, gu: np.ndarray) -> Estimate:
        """Advance one control period to time ``t`` with measurement ``y``.

        ``gu`` is g(q)u of the command that was actually applied (after saturation) over
        the period that just ended: the acceleration the input produced according to the
        nominal model. Feeding anything else makes a false disturbance estimate.
        """

    def gains(self) -> dict[str, np.ndarray]:
        """The gains this observer runs with, as named arrays with one row per coordinate
        (declared order), recorded in the run's log (API 1.3). Tuners and certificates read
        ``"H"`` (n, 2) [h1, h2] and ``"L"`` (n, p+1) [l0..lp], the injection gains of eq.
        (12), and ``"poles"`` (n, p+3), the error poles they were designed for; other names
        are the plugin's own. Default: none declared."""
        return {}

    @classmethod
    def gains_table(cls, gains: dict[str, np.ndarray]) -> dict:
        """The keys of this plugin's scenario table that make it run with ``gains`` (a tuner's
        "H" and "L"): what ``tune --gains-out`` writes (API 1.3). Raise ConfigError for gains
        it cannot take; default: it takes none."""
        raise gains_not_settable(cls, "observer")
