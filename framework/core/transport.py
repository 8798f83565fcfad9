"""Transport plugin interface: the loop's only link to a robot, simulated or real.

Shaped like python-can's ``BusABC`` (one small base, backends by name) with the
lifecycle of a ros2_control hardware component:

    unconfigured --configure--> inactive --activate--> active --deactivate--> inactive
          any --(fault)--> error          inactive --cleanup--> unconfigured

``read``/``write`` are allowed only while active. A backend overrides the ``on_*`` hooks;
raising in any of them puts the transport into ``error``.

The contract with the loop (framework/core/loop.py):

- ``clock`` (framework/core/clock.py) is the transport's, chosen when it is built from the
  scenario's ``[transport] clock`` among ``allowed_clocks()`` (the first is the default). The
  loop paces a ``realtime`` transport, always; it never reads a clock for the others.
- ``read(deadline)``: ``deadline`` is the ``time.perf_counter()`` instant by which a paced
  read must return (a late answer is then a missing sample, NaN), None when the clock is not
  realtime. ``Measurement.t`` is the tick's time on the run's clock: k T for the k-th read
  since activation, on every backend.
- Ground truth stays behind the transport: a backend that simulates the robot (the
  simulator, an emulator) says so with ``needs_plant(params)`` and is then built with the
  scenario's ``Plant``; the Context that every plugin gets holds none.
- A lost link is ``LinkLost`` (framework/core/outcomes.py): the loop makes a safe stop.
"""

from __future__ import annotations

import enum
import warnings
from abc import ABC, abstractmethod
from dataclasses import asdict, dataclass

import numpy as np

from .clock import CLOCKS, Clock
from .context import Context
from .errors import ConfigError, UserError
from .outcomes import LinkLost  # noqa: F401  (re-exported: transports raise it from here)
from .types import Measurement


class State(enum.Enum):
    UNCONFIGURED = "unconfigured"
    INACTIVE = "inactive"
    ACTIVE = "active"
    ERROR = "error"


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
    #: Deprecated (API 1.0): never set now; a paced read gets its deadline as read(deadline).
    read_by: float | None = None

    def __init__(self, params, context: Context, plant=None):
        self.params = params
        self.context = context
        #: The simulated robot, for a backend whose ``needs_plant(params)`` is true; else None.
        self.plant = plant
        self.state = State.UNCONFIGURED
        self.counters = Counters()
        self.fault: str | None = None
        self.clock: Clock = self.allowed_clocks()[0]

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if "free_running" in cls.__dict__:          # the 1.0 way of saying the clock
            warnings.warn(f"{cls.__qualname__}.free_running is deprecated: override allowed_clocks() "
                          "(framework/core/clock.py) instead", DeprecationWarning, stacklevel=2)
            if cls.__dict__["free_running"] and "allowed_clocks" not in cls.__dict__:
                cls.allowed_clocks = lambda self: (Clock.FREE,)

    # --- what the backend is ---------------------------------------------------------------
    @classmethod
    def needs_plant(cls, params) -> bool:
        """Whether this backend, with these parameters, simulates the robot (the simulator, an
        emulator): then it is built with the scenario's Plant. Hardware: False."""
        return False

    def allowed_clocks(self) -> tuple[Clock, ...]:
        """The clocks this backend can run on with its parameters, the default first. A
        device on a real link runs on the wall clock only."""
        return (Clock.REALTIME,)

    def use_clock(self, asked: str | None, where: str = "[transport] clock") -> Clock:
        """Run on ``asked`` (a name of framework/core/clock.py; None: the default), if this backend
        allows it; else a one-line ConfigError at ``where``. Called once, before ``open``."""
        allowed = self.allowed_clocks()
        if asked is not None:
            if asked not in CLOCKS or Clock(asked) not in allowed:
                why = "" if asked not in CLOCKS else f" for this backend ({self.clock_note()})"
                raise ConfigError(f"{asked!r} is not allowed{why}; allowed: "
                                  + ", ".join(f"'{c}'" for c in allowed), where)
            self.clock = Clock(asked)
        return self.clock

    def clock_note(self) -> str:
        """Why the allowed clocks are what they are, for the error that refuses another."""
        return "a real device runs on the wall clock"

    @property
    def free_running(self) -> bool:
        """Deprecated (API 1.0): ``clock is Clock.FREE``."""
        warnings.warn("Transport.free_running is deprecated: read Transport.clock", DeprecationWarning, stacklevel=2)
        return self.clock is Clock.FREE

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
        """Deprecated (API 1.0): a read's deadline is now its argument. Returns ``until``."""
        warnings.warn("Transport.wait_limit is deprecated: a paced read gets its deadline as read(deadline)",
                      DeprecationWarning, stacklevel=2)
        return until

    # --- data -------------------------------------------------------------------------
    @abstractmethod
    def read(self, deadline: float | None = None) -> Measurement:
        """The newest measurement, at t = k T for the k-th read since activation. A paced
        loop gives the ``deadline`` (``time.perf_counter``) by which to return: an answer
        not in by then is a missing sample (NaN). Raises LinkLost when the robot cannot be
        reached."""

    @abstractmethod
    def write(self, u: np.ndarray) -> None:
        """Apply the (already saturated) command u until the next write."""
