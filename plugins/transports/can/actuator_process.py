"""Emulated MIT actuators (emulator.py) and the simulated robot behind them in a process of
their own (emulator_process.py), reached over one socket-pair bus per CAN channel
(pipe_bus.py). The fault injection of the emulator is forwarded to it."""

from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np

from ..emulator_process import EmulatorFailed, EmulatorProcess
from . import mit

TARGET = "biped_adrc.plugins.transports.can.emulator:serve"


class ActuatorProcess(EmulatorProcess):
    """Motors ``ids`` (motor j on bus ``bus_of[j]``, the socket end ``fds[bus]``) driving a
    copy of ``plant`` in a child process; ``kwargs`` go to ActuatorEmulator."""

    def __init__(self, plant, ids: Sequence[int], limits: mit.Limits, fds: Sequence[int], bus_of: Sequence[int],
                 **kwargs):
        super().__init__(TARGET, plant, {"ids": list(ids), "limits": limits, "fds": list(fds),
                                         "bus_of": list(bus_of), **kwargs}, name="can-actuators", fds=tuple(fds))
        self._fault: str | None = None

    def silence(self, ids: Iterable[int] | None = None) -> None:
        self.call("silence", None if ids is None else list(ids))

    def resume(self) -> None:
        self.call("resume")

    def reply_with_id(self, motor_id: int, reported: int, count: int = 1) -> None:
        self.call("reply_with_id", motor_id, reported, count)

    def send_error_frame(self, bus: int = 0) -> None:
        self.call("send_error_frame", bus)

    @property
    def fault(self) -> str | None:
        """Why the emulated robot stopped, if it did (kept after the process ends)."""
        if self.running:
            try:
                self._fault = self.get("fault")
            except EmulatorFailed as exc:
                self._fault = str(exc)
        return self._fault

    def stop(self) -> None:
        _ = self.fault
        super().stop()

    def sampled_truth(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) as each motor's latest reply sampled it (emulator.py)."""
        return self.plant_state.at(None)

    def progress(self) -> tuple[float, float]:
        """Lockstep: (frames the motors have served, replies they sent)."""
        return self.plant_state.progress()
