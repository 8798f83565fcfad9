"""Controller plugin interface: estimate and reference in, actuator command out."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from .context import Context
from .gains import gains_not_settable
from .linear_forms import StackedLawForm
from .types import Estimate, ReferenceSample


class Controller(ABC):
    """Computes the command u (one entry per actuated coordinate).

    ``g_inv`` is the inverse of the actuated block of g(q) at the measured position,
    given every tick so that model-based laws (eq. 13) need not recompute it.
    Saturation is applied by the loop after this, always.
    """

    Params: type

    def __init__(self, params, context: Context):
        self.params = params
        self.context = context

    def attach(self, reference) -> None:
        """Told the run's Reference once, before the first tick (a law of the state, such as
        one on virtual constraints, evaluates it itself); default: nothing."""

    def reset(self) -> None:
        """Clear internal state (integrators, filters)."""

    @abstractmethod
    def compute(self, t: float, estimate: Estimate, ref: ReferenceSample, g_inv: np.ndarray) -> np.ndarray:
        """Return u (m-vector)."""

    def linear_form(self) -> StackedLawForm | None:
        """This law's ``compute`` as a linear form the tick can run compiled (API 1.4,
        core/linear_forms.py); None (the default): run ``compute``."""
        return None

    def saturated(self, u_applied: np.ndarray) -> None:
        """Told the command that was really applied (for anti-windup); default: ignore."""

    def gains(self) -> dict[str, np.ndarray]:
        """The gains this law runs with, as named arrays with one row per driven coordinate,
        recorded in the run's log (API 1.3). Tuners and certificates read ``"K"`` (m, 2)
        [k_p, k_d] of eq. (13) and ``"poles"`` (m, 2), the poles K was designed for; other
        names are the plugin's own. Default: none declared."""
        return {}

    @classmethod
    def gains_table(cls, gains: dict[str, np.ndarray]) -> dict:
        """The keys of this plugin's scenario table that make it run with ``gains`` (a tuner's
        "K"): what ``tune --gains-out`` writes (API 1.3). Raise ConfigError for gains it
        cannot take; default: it takes none."""
        raise gains_not_settable(cls, "controller")
