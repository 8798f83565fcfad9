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

import numpy as np

from ..model.input_gain import InputGain
from ..model.robot import Robot


@dataclass(frozen=True)
class Context:
    nominal: Robot                 # the controller's model
    actuated: np.ndarray           # indices (declared order) of the driven coordinates
    input_gain: InputGain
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
