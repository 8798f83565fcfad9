"""What ends a run before its time: raised inside a tick, caught by the loop, recorded as
the run's status (an event of that kind); the log keeps everything up to then.

- ``LinkLost`` (status ``safe_stop``): the robot cannot be reached (device gone, replies
  stopped); the loop commands a safe stop.
- ``PlantDiverged`` (status ``diverged``): the simulated robot blew up (too large a physics
  step for the contact stiffness, or a closed loop driven to infinity).
- ``PlantFell`` (status ``fell``): the simulated robot fell -- a link's centre of mass went
  below the ground, which only the feet may touch.

Outside a run (a transport opened by hand, a plant stepped by a test) each is a UserError:
one line, exit status 2.
"""

from __future__ import annotations

from .errors import UserError


class RunEnded(UserError):
    """A run-ending outcome; ``status`` names the event the loop records."""

    status = "ended"
    #: Whether the loop commands the transport's safe stop before closing it.
    safe_stop = False


class LinkLost(RunEnded):
    """The link to the robot is gone (device vanished, replies stopped): make a safe stop."""

    status = "safe_stop"
    safe_stop = True


class PlantDiverged(RunEnded):
    """The integration blew up (too large a physics step for the contact stiffness)."""

    status = "diverged"


class PlantFell(RunEnded):
    """The simulated robot fell: a link's centre of mass is below the ground."""

    status = "fell"
