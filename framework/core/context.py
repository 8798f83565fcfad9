"""What every plugin is built with: the controller's nominal model and the loop's timing.

Parameters (each plugin's frozen ``Params``) stay apart from this shared, read-only setup
and from each plugin's own state. It holds no ground truth: the simulated robot (Plant)
reaches only the transports that simulate it (Transport.needs_plant), so an observer, a
controller, a reference or a tuner sees what it would see on hardware.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np


class NominalModel(Protocol):
    """The controller's model of the robot, as every plugin may use it (model.robot.Robot is
    one): coordinates in their declared order, and the terms of eq. (3)."""

    n: int
    names: tuple[str, ...]
    tip_names: tuple[str, ...]

    def mass_matrix(self, q: np.ndarray) -> np.ndarray: ...          # M(q), CRBA
    def bias(self, q: np.ndarray, v: np.ndarray) -> np.ndarray: ...   # C(q, q') q' + G(q), RNEA at a = 0
    def gravity_forces(self, q: np.ndarray) -> np.ndarray: ...        # G(q)


class InputGainModel(Protocol):
    """g(q) of eq. (5) on the driven coordinates (model.input_gain.InputGain is one). It may
    also offer ``compiled_tick(observer_form, law_form, saturation)``: the tick as one compiled
    call for those linear forms, or None (core/tick.py asks for it where the tick allows)."""

    kind: str                      # "mass_matrix" (g = M^-1 S) or "constant" (g = b0 S)
    b0: float

    def at(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...  # (g (n x m), g_aa^-1)


@dataclass(frozen=True)
class Context:
    nominal: NominalModel          # the controller's model
    actuated: np.ndarray           # indices (declared order) of the driven coordinates
    input_gain: InputGainModel
    period: float                  # control period, s
    seed: int = 0
    base_dir: Path | None = None   # folder of the scenario file, for relative paths
    extras: dict = field(default_factory=dict)

    @property
    def plant(self) -> None:
        """Deprecated (API 1.0, never part of the contract): ground truth is the transport's
        (Transport.plant). Always None."""
        warnings.warn("Context.plant is gone: the simulated robot reaches only the transports that simulate it "
                      "(Transport.plant)", DeprecationWarning, stacklevel=2)
        return None

    @property
    def n(self) -> int:
        return self.nominal.n

    @property
    def m(self) -> int:
        return len(self.actuated)
