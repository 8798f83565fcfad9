"""Transport plugin interface: the loop's only link to a robot, simulated or real.

Shaped like python-can's ``BusABC`` (one small base, backends by name; ``recv()`` around a
backend's ``_recv_internal()``) with the lifecycle of a ros2_control hardware component
(``read(time, period)``/``write(time, period)`` around the backend's own):

    unconfigured --configure--> inactive --activate--> active --deactivate--> inactive
          any --(fault)--> error          inactive --cleanup--> unconfigured

A backend overrides the ``on_*`` hooks; raising in any lifecycle hook puts the transport into
``error``. The base owns time and state: ``read``/``write`` refuse a transport that is not
active, ``read`` counts the reads since activation and stamps the k-th with t = k T, and
only then call the backend's ``on_read(t, deadline)`` / ``on_write(u)``.

The contract with the loop (framework/core/loop.py):

- ``kind``: a ``simulator`` (the simulated robot behind a sensor model: what ``simulate``,
  ``compare``, ``tune --check``, ``sweep`` and ``gait check`` run) or a ``device`` (a link to
  a robot, real or emulated: what ``hil`` and ``bench --transport`` run).
- ``clock`` (framework/core/clock.py) is the transport's, chosen when it is built from the
  scenario's ``[transport] clock`` among ``allowed_clocks()`` (the first is the default). The
  loop paces a ``realtime`` transport, always; it never reads a clock for the others.
- ``read(deadline)``: ``deadline`` is the ``time.perf_counter()`` instant by which a paced
  read must return (a late answer is then a missing sample, NaN), None when the clock is not
  realtime; ``answer_by`` is how long a backend then waits. ``Measurement.t`` is the tick's
  time on the run's clock: k T for the k-th read since activation, on every backend.
- ``provides``: the sensor channels its measurements carry (framework/core/channels.py).
- Ground truth stays behind the transport: a backend that simulates the robot (the
  simulator, an emulator) says so with ``needs_plant(params)`` and is then built with the
  scenario's plant (``SimulatedRobot``); the Context that every plugin gets holds none.
- A lost link is ``LinkLost`` (framework/core/outcomes.py): the loop makes a safe stop.
"""

from __future__ import annotations

import enum
import warnings
from abc import ABC
from dataclasses import asdict, dataclass
from typing import Protocol

import numpy as np

from .channels import JOINT_POSITIONS
from .clock import CLOCKS, Clock
from .context import Context
from .errors import ConfigError, UserError
from .outcomes import LinkLost  # noqa: F401  (re-exported: transports raise it from here)
from .types import Measurement

SIMULATOR = "simulator"
DEVICE = "device"
KINDS = (SIMULATOR, DEVICE)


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


class SimulatedRobot(Protocol):
    """The plant a backend whose ``needs_plant`` is true is built with (model.plant.Plant is
    one): the true robot, declared coordinate order. ``step`` raises ``PlantDiverged`` or
    ``PlantFell`` (framework/core/outcomes.py) when the robot blows up or falls."""

    n: int
    t: float
    q: np.ndarray                  # positions (a new array)
    v: np.ndarray                  # velocities
    tip_forces: np.ndarray         # (k, 3) world contact forces at the end of the last step
    tip_positions: np.ndarray      # (k, 3) world positions of the tips then (1.3)

    def step(self, u: np.ndarray, duration: float, dt: float) -> None: ...   # hold u, RK4 sub-steps of ~dt
    def stable_at(self, dt: float) -> bool: ...
    def max_stable_step(self) -> float: ...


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
    """One robot link. Subclasses set ``Params`` and ``kind`` and implement ``on_read`` and
    ``on_write``."""

    Params: type
    #: ``SIMULATOR`` or ``DEVICE`` (the default: the base's other defaults are a real device's).
    kind: str = DEVICE
    #: The sensor channels of its measurements (framework/core/channels.py); a backend whose
    #: channels depend on its parameters sets them in ``__init__``.
    provides: tuple[str, ...] = (JOINT_POSITIONS,)
    #: Deprecated (API 1.0): never set now; a paced read gets its deadline as read(deadline).
    read_by: float | None = None

    def __init__(self, params, context: Context, plant: SimulatedRobot | None = None):
        self.params = params
        self.context = context
        #: The simulated robot, for a backend whose ``needs_plant(params)`` is true; else None.
        self.plant = plant
        self.state = State.UNCONFIGURED
        self.counters = Counters()
        self.fault: str | None = None
        self.clock: Clock = self.allowed_clocks()[0]
        #: Reads since activation: the k of the read in progress, inside ``on_read``.
        self.reads = 0

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if cls.kind not in KINDS:
            raise TypeError(f"{cls.__qualname__}.kind = {cls.kind!r}; allowed: {', '.join(map(repr, KINDS))}")
        if "free_running" in cls.__dict__:          # the 1.0 way of saying the clock
            warnings.warn(f"{cls.__qualname__}.free_running is deprecated: override allowed_clocks() "
                          "(framework/core/clock.py) instead", DeprecationWarning, stacklevel=2)
            if cls.__dict__["free_running"] and "allowed_clocks" not in cls.__dict__:
                cls.allowed_clocks = lambda self: (Clock.FREE,)
        own = [name for name in ("read", "write") if name in cls.__dict__]   # the 1.2 way of reading and writing
        if own:
            warnings.warn(f"{cls.__qualname__} overrides {' and '.join(n + '()' for n in own)}, deprecated since API "
                          f"1.3 and removed in 2.0: override {' and '.join('on_' + n + '()' for n in own)} instead (the "
                          "base class then checks the state and stamps t = k T)", DeprecationWarning, stacklevel=3)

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
        self.reads = 0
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
        """The error of a read or write outside the active state."""
        return RuntimeError(f"transport is {self.state.value}; read/write need it active (call open())")

    def start_emulator(self):
        """The emulator behind this device (a board on a pty, ...), started on its own on the
        scenario's plant with this transport's settings, for a host elsewhere to reach
        (``biped-adrc emulate``); stop it with its ``stop()``. The base has none."""
        raise TransportError(f"the {type(self).__name__} backend has no emulator to start on its own")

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
    def read(self, deadline: float | None = None) -> Measurement:
        """The newest measurement, at t = k T for the k-th read since activation: the
        backend's ``on_read(t, deadline)``, once the transport is checked to be active."""
        if self.state is not State.ACTIVE:
            raise self._inactive()
        k = self.reads
        meas = self.on_read(k * self.period, deadline)
        self.reads = k + 1
        return meas

    def write(self, u: np.ndarray) -> None:
        """Apply the (already saturated) command u until the next write: the backend's
        ``on_write(u)``, once the transport is checked to be active."""
        if self.state is not State.ACTIVE:
            raise self._inactive()
        self.on_write(u)

    def on_read(self, t: float, deadline: float | None) -> Measurement:
        """The backend's read: the measurement of the tick at ``t`` (= k T, ``reads`` = k). A
        paced loop gives the ``deadline`` (``time.perf_counter``) by which to return: an
        answer not in by then is a missing sample (NaN). Raises LinkLost when the robot
        cannot be reached."""
        raise NotImplementedError(f"{type(self).__qualname__} implements neither on_read nor read")

    def on_write(self, u: np.ndarray) -> None:
        """The backend's write: apply the (already saturated) command u until the next one."""
        raise NotImplementedError(f"{type(self).__qualname__} implements neither on_write nor write")

    def answer_by(self, until: float, deadline: float | None) -> float | None:
        """How long a read waits for its answer: None in lockstep (every answer is awaited,
        with no limit but LIVENESS_TIMEOUT_S), else the backend's own limit ``until`` or the
        paced loop's ``deadline`` (None: none), whichever comes first."""
        if self.clock is Clock.LOCKSTEP:
            return None
        return until if deadline is None or until < deadline else deadline
