"""An emulated Brat board (the Python board, or the firmware on simavr) in its own process
(emulator_process.py), behind the same pty a real board's port would be: the host opens
:attr:`BoardProcess.slave_path` with pyserial and speaks docs/protocol.md to it.

The control loop's process then only reads and writes the pty; the board's thread and the
plant it steps run elsewhere. The plant's true state comes back through shared memory, for
the run's metrics only (the host's measurement is what the STATE frames say); so, in
lockstep, does how much of the host's traffic the board has served.
"""

from __future__ import annotations

import time

import numpy as np

from biped_adrc.model.actuators.dc_motor import DCMotor, DCMotorParams  # beyond the API: the board's motors

from ..emulator_process import EmulatorProcess
from .calibration import Calibration

TARGETS = {"python": "biped_adrc.plugins.transports.arduino.python_board:serve",
           "simavr": "biped_adrc.plugins.transports.arduino.simavr_board:serve"}


class BoardProcess(EmulatorProcess):
    """``firmware`` 'python' or 'simavr' on a copy of ``plant`` in a child process; in
    lockstep with a host of control period ``period`` (None: in real time).

    Public attributes of the board in the child (``received``, ``sent``, ``watchdog_trips``,
    ``max_abs_output``, ...) read as attributes here (a copy, fetched on each access)."""

    def __init__(self, firmware: str, plant, calibration: Calibration,
                 motor: DCMotor | DCMotorParams | None = None, baud: int = 1_000_000, period: float | None = None,
                 **kwargs):
        if firmware not in TARGETS:
            raise ValueError(f"firmware '{firmware}' is not one of {', '.join(TARGETS)}")
        params = motor.params if isinstance(motor, DCMotor) else (motor or DCMotorParams())
        super().__init__(TARGETS[firmware], plant, {"calibration": calibration, "motor": params, "baud": int(baud),
                                                    "period": period, **kwargs}, name=f"{firmware}-board")
        self.firmware = firmware
        self.baud = baud
        self.lockstep = period is not None
        self.slave_path: str = self.info["slave_path"]

    def truth(self) -> tuple[np.ndarray, np.ndarray]:
        """The plant's true joint positions and velocities (for run metrics): in lockstep the
        sample of the newest STATE; in real time its newest published step, carried forward
        to this instant."""
        return self.plant_state.at(None if self.lockstep else time.perf_counter())

    def progress(self) -> tuple[float, float]:
        """Lockstep: (bytes of the host's the board has finished with, bytes it has answered)."""
        return self.plant_state.progress()

    def __getattr__(self, name: str):
        if name.startswith("_"):
            raise AttributeError(name)
        return self.get(name)
