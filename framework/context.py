"""What every plugin is built with: the controller's nominal model and the loop's timing.

Parameters (each plugin's frozen ``Params``) stay apart from this shared, read-only setup
and from each plugin's own state.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .input_gain import InputGain
from .robot import Robot


@dataclass(frozen=True)
class Context:
    nominal: Robot                 # the controller's model
    actuated: np.ndarray           # indices (declared order) of the driven coordinates
    input_gain: InputGain
    period: float                  # control period, s
    seed: int = 0
    base_dir: Path | None = None   # folder of the scenario file, for relative paths
    plant: Any = None              # framework.plant.Plant for simulated and emulated backends
    extras: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        return self.nominal.n

    @property
    def m(self) -> int:
        return len(self.actuated)
