"""Sensor channels by name: what a transport measures and what an observer is given.

A measurement carries its channels by name (``Measurement.channels``): ``joint_positions``
(y = q, eq. 12's output) is every transport's, held in ``Measurement.q``; further channels
(an IMU, say) go in ``Measurement.sensors`` under names of their own. A transport lists
the channels it provides in ``Transport.provides``, an observer those it needs in
``Observer.needs``; a scenario that pairs an observer with a transport lacking one of
its channels is refused when it is built. Ground truth (``true_q``, ``true_v``, the tips)
is no channel: no observer is given it.
"""

from __future__ import annotations

from .errors import ConfigError

JOINT_POSITIONS = "joint_positions"


def require(observer, transport, names: dict, where: str) -> None:
    """A one-line ConfigError at ``where`` unless ``transport`` provides every channel
    ``observer`` needs (``names``: the plugins' names by kind, for the message)."""
    provided = tuple(transport.provides)
    missing = [c for c in observer.needs if c not in provided]
    if missing:
        raise ConfigError(f"observer '{names['observer']}' needs the sensor channel(s) {', '.join(missing)}, which "
                          f"transport '{names['transport']}' does not provide (it provides {', '.join(provided)})",
                          where)


def needs_more(observer) -> bool:
    """Whether ``observer`` needs channels beyond the joint positions (then the tick gives it
    each measurement's ``sensors`` through ``Observer.sense``)."""
    return any(c != JOINT_POSITIONS for c in getattr(observer, "needs", (JOINT_POSITIONS,)))
