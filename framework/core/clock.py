"""The clock a run's loop follows: the transport says which.

- ``free``: the simulator. The loop runs as fast as it computes and never reads a clock;
  a run depends on the scenario and the seed alone.
- ``lockstep``: emulated hardware. The emulator advances its plant (and simavr its AVR
  cycles) by exactly one control period per command and the host waits for every answer,
  with no deadline but a liveness timeout of seconds (PX4's SITL lockstep, CARLA's and
  Webots' synchronous modes). The bytes and frames are those of the real link; only the
  waiting changes, so a run depends on the scenario and the seed alone, on any machine and
  under any load.
- ``realtime``: paced on the monotonic clock (realtime.Pacer), each read bounded by a
  deadline. A real device always runs so; the loop never runs such a transport unpaced.

On every clock a tick's time is t_k = k T (``Measurement.t``), the reference's schedule.
"""

from __future__ import annotations

import enum


class Clock(str, enum.Enum):
    FREE = "free"
    LOCKSTEP = "lockstep"
    REALTIME = "realtime"

    def __str__(self) -> str:
        return self.value


CLOCKS = tuple(c.value for c in Clock)

#: How long a lockstep host waits for an emulator's answer before the link counts as lost:
#: long enough for any machine, however loaded, to serve one period.
LIVENESS_TIMEOUT_S = 10.0
