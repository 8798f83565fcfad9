"""The example device emulated on the scenario's plant, in a thread, behind its end of a
datagram socket pair: the same datagrams (datagram.py) a device on the network answers.

Its time is the host's (lockstep): a period of its robot ends at each SAMPLE, so a run is the
same on any machine, under any load. Its watchdog counts in that time: a period that ends
more than ``watchdog`` seconds after the last COMMAND makes the device hold zero effort (a
safe stop; ``watchdog_trips``) until the next COMMAND. A host that goes away stops its time:
the robot stands still. A robot that falls or blows up (the plant's ``PlantFell`` /
``PlantDiverged``) ends the device: ``ended`` holds the outcome, and it answers no more.
"""

from __future__ import annotations

import socket
import threading

import numpy as np

from biped_adrc.api import RunEnded

from .datagram import COMMAND, HELLO, SAMPLE, STATE, pack, unpack


class DeviceEmulator:
    """Serves ``sock`` with ``plant`` (period ``period``, RK4 sub-steps of ``physics_dt``,
    ``m`` efforts a COMMAND) until ``stop()``."""

    def __init__(self, sock: socket.socket, plant, m: int, period: float, physics_dt: float, watchdog: float):
        self.sock, self.plant, self.period, self.physics_dt, self.watchdog = sock, plant, period, physics_dt, watchdog
        self.held = np.zeros(m)
        self.truth = (plant.q, plant.v, plant.tip_forces)     # of the newest STATE, for the run's metrics
        self.served = -1                 # seq of the newest HELLO or SAMPLE dealt with (answered or not)
        self.silent = False              # fault injection: SAMPLEs go unanswered
        self.ended: RunEnded | None = None
        self.watchdog_trips = 0
        self.rejected = 0
        self._since_command = 0.0
        self._started = False
        self._stop = threading.Event()
        sock.settimeout(0.1)
        self._thread = threading.Thread(target=self._serve, name="udp-device", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join()
        self.sock.close()

    def _serve(self) -> None:
        while not self._stop.is_set():
            try:
                message = unpack(self.sock.recv(65536))
            except socket.timeout:
                continue
            except OSError:
                return
            if message is None or (message[0] == COMMAND and len(message[2]) != len(self.held)):
                self.rejected += 1
            elif message[0] == COMMAND:
                self.held = message[2]
                self._since_command = 0.0
            elif message[0] in (HELLO, SAMPLE):
                self._answer(*message[:2])

    def _answer(self, kind: int, seq: int) -> None:
        if self.ended is None:
            try:
                self._period(kind)
            except RunEnded as outcome:
                self.ended = outcome
        if self.ended is None and not self.silent:
            self.sock.send(pack(STATE, seq, self.truth[0]))
        self.served = seq

    def _period(self, kind: int) -> None:
        """A HELLO restarts the periods; a SAMPLE after the first ends one."""
        if kind == HELLO or not self._started:
            self._started = kind == SAMPLE
            return
        self._since_command += self.period
        if self._since_command > self.watchdog + 1e-9 and self.held.any():
            self.held = np.zeros_like(self.held)
            self.watchdog_trips += 1
        plant = self.plant
        plant.step(self.held, self.period, self.physics_dt)
        self.truth = (plant.q, plant.v, plant.tip_forces)
