"""Transport plugin interface: the loop's only link to a robot, simulated or real.

Shaped like python-can's ``BusABC`` (one small base, backends by name) with the
lifecycle of a ros2_control hardware component:

    unconfigured --configure--> inactive --activate--> active --deactivate--> inactive
          any --(fault)--> error          inactive --cleanup--> unconfigured

``read``/``write`` are allowed only while active. A backend overrides the ``on_*`` hooks;
raising in any of them puts the transport into ``error``.
"""

from __future__ import annotations

import enum
from abc import ABC, abstractmethod
from dataclasses import asdict, dataclass

import numpy as np

from .context import Context
from .errors import UserError
from .types import Measurement


class State(enum.Enum):
    UNCONFIGURED = "unconfigured"
    INACTIVE = "inactive"
    ACTIVE = "active"
    ERROR = "error"


class LinkLost(Exception):
    """The link to the robot is gone (device vanished, replies stopped): make a safe stop."""


class TransportError(UserError):
    """A transport that cannot start (no such device, busy port, bad settings)."""


LINK_SILENCE_S = 0.010      # the silence a lost link is declared after, when max_missed is not set


def missed_limit(max_missed: int | None, period: float) -> int:
    """Consecutive periods without a reply that make a lost link: ``max_missed`` if given,
    else as many periods as LINK_SILENCE_S holds, at least two (2 at 200 Hz, 10 at 1 kHz)."""
    if max_missed is not None:
        return max_missed
    return max(2, int(round(LINK_SILENCE_S / period)))


def check_max_missed(value) -> None:
    """The ``max_missed`` key of a hardware transport: none or a positive integer."""
    if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
        raise ValueError(f"key 'max_missed' must be a positive integer (or absent: 10 ms of periods), got {value!r}")


@dataclass
class Counters:
    frames_sent: int = 0
    frames_received: int = 0
    crc_errors: int = 0
    timeouts: int = 0
    overruns: int = 0

    def as_dict(self) -> dict:
        return asdict(self)


class Transport(ABC):
    """One robot link. Subclasses set ``Params`` and implement ``read``/``write``."""

    Params: type
    #: True for the simulator: the loop runs as fast as it can and never reads a clock.
    free_running: bool = False
    #: Set by a paced loop before each read: the time (``time.perf_counter``) by which read()
    #: should return, a fixed share of the tick's period after its deadline (Pacer.read_by). A
    #: backend waiting for its robot's answer stops waiting then (a timeout), so that a late
    #: answer costs one sample instead of the next deadlines. None (unpaced): its own timeouts.
    read_by: float | None = None

    def __init__(self, params, context: Context):
        self.params = params
        self.context = context
        self.state = State.UNCONFIGURED
        self.counters = Counters()
        self.fault: str | None = None

    @property
    def period(self) -> float:
        """The control period this link is run at, s."""
        return self.context.period

    # --- lifecycle ------------------------------------------------------------------
    def _transition(self, expected: State, hook, target: State) -> None:
        if self.state is not expected:
            raise RuntimeError(f"transport is {self.state.value}, expected {expected.value}")
        try:
            hook()
        except Exception as exc:
            self.state = State.ERROR
            self.fault = str(exc) or type(exc).__name__
            raise
        self.state = target

    def configure(self) -> None:
        self._transition(State.UNCONFIGURED, self.on_configure, State.INACTIVE)

    def activate(self) -> None:
        self._transition(State.INACTIVE, self.on_activate, State.ACTIVE)

    def deactivate(self) -> None:
        self._transition(State.ACTIVE, self.on_deactivate, State.INACTIVE)

    def cleanup(self) -> None:
        self._transition(State.INACTIVE, self.on_cleanup, State.UNCONFIGURED)

    def on_configure(self) -> None: ...
    def on_activate(self) -> None: ...
    def on_deactivate(self) -> None: ...
    def on_cleanup(self) -> None: ...

    def safe_stop(self) -> None:
        """Command zero effort if the link still allows it. Never raises."""
        try:
            self.on_safe_stop()
        except Exception:
            pass

    def on_safe_stop(self) -> None: ...

    def _inactive(self) -> RuntimeError:
        """The error of a read or write outside the active state (backends raise it)."""
        return RuntimeError(f"transport is {self.state.value}; read/write need it active (call open())")

    def open(self) -> "Transport":
        self.configure()
        self.activate()
        return self

    def close(self) -> None:
        if self.state is State.ACTIVE:
            self.safe_stop()
            self.deactivate()
        if self.state is State.INACTIVE:
            self.cleanup()
        elif self.state is State.ERROR:
            try:
                self.on_cleanup()
            except Exception:
                pass

    def __enter__(self) -> "Transport":
        return self.open()

    def __exit__(self, *exc) -> None:
        self.close()

    def wait_limit(self, until: float) -> float:
        """``until``, or ``read_by`` if that comes first: how long a read may wait."""
        by = self.read_by
        return until if by is None or until < by else by

    # --- data -------------------------------------------------------------------------
    @abstractmethod
    def read(self) -> Measurement:
        """The newest measurement. Raises LinkLost when the robot cannot be reached."""

    @abstractmethod
    def write(self, u: np.ndarray) -> None:
        """Apply the (already saturated) command u until the next write."""
