"""An emulated Brat board (the Python board, or the firmware on simavr) in its own process
(emulator_process.py), behind the same pty a real board's port would be: the host opens
:attr:`BoardProcess.slave_path` with pyserial and speaks docs/protocol.md to it.

The control loop's process then only reads and writes the pty; the board's thread and the
plant it steps run elsewhere. The plant's true state comes back through shared memory, for
the run's metrics only (the host's measurement is what the STATE frames say).
"""

from __future__ import annotations

import time

import numpy as np

from biped_adrc.motor import DCMotor, DCMotorParams

from ..emulator_process import EmulatorProcess
from .calibration import Calibration

TARGETS = {"python": "biped_adrc.plugins.transports.arduino.python_board:serve",
           "simavr": "biped_adrc.plugins.transports.arduino.simavr_board:serve"}


class BoardProcess(EmulatorProcess):
    """``firmware`` 'python' or 'simavr' on a copy of ``plant`` in a child process.

    Public attributes of the board in the child (``received``, ``sent``, ``watchdog_trips``,
    ``max_abs_output``, ...) read as attributes here (a copy, fetched on each access)."""

    def __init__(self, firmware: str, plant, calibration: Calibration,
                 motor: DCMotor | DCMotorParams | None = None, baud: int = 1_000_000, **kwargs):
        if firmware not in TARGETS:
            raise ValueError(f"firmware '{firmware}' is not one of {', '.join(TARGETS)}")
        params = motor.params if isinstance(motor, DCMotor) else (motor or DCMotorParams())
        super().__init__(TARGETS[firmware], plant, {"calibration": calibration, "motor": params, "baud": int(baud),
                                                    **kwargs}, name=f"{firmware}-board")
        self.firmware = firmware
        self.baud = baud
        self.slave_path: str = self.info["slave_path"]

    def truth(self) -> tuple[np.ndarray, np.ndarray]:
        """The plant's true joint positions and velocities now (for run metrics): its newest
        published step, carried forward to this instant."""
        return self.plant_state.at(time.perf_counter())

    def __getattr__(self, name: str):
        if name.startswith("_"):
            raise AttributeError(name)
        return self.get(name)
