"""The plugin authoring API of biped-adrc: everything a third-party plugin needs, in one import.

    from biped_adrc.api import Observer, Estimate, Context, ConfigError

A plugin package imports ``biped_adrc.api`` and nothing else from ``biped_adrc``; the
modules behind it may be reorganised, this surface stays. docs/plugins.md is the guide,
docs/examples/biped-adrc-leso/ a complete out-of-tree package (an observer, a simulator and
a device).

What is stable (changed only with a new major version of ``API_VERSION``, and then with a
deprecation first; a minor version only adds):

- The names in ``__all__`` below, their constructor signatures and the methods the loop
  calls:
    * ``Observer``: ``__init__(params, context)``, ``reset(t0, y0) -> Estimate``,
      ``update(t, y, gu) -> Estimate`` (eq. 12's inputs: the measured positions and g(q)u
      of the command applied over the period that just ended); ``needs`` (1.3: the
      sensor channels it needs; a transport without one is refused when the scenario is
      built) and ``sense(t, sensors)`` (1.3: given, before each reset/update, the channels
      beyond the joint positions when ``needs`` names any); optionally (1.3)
      ``gains() -> dict`` (its gains as named arrays, one row per coordinate: ``"H"``,
      ``"L"`` of eq. 12 and the ``"poles"`` they were placed at are what tuners and
      certificates read; the log records them all) and the classmethod
      ``gains_table(gains) -> dict`` (the keys of its scenario table that run designed
      gains: what ``tune --gains-out`` writes);
    * ``Controller``: ``__init__(params, context)``, ``reset()``,
      ``compute(t, estimate, ref, g_inv) -> u`` (eq. 13's inputs), ``saturated(u_applied)``,
      ``attach(reference)`` (told the run's reference once, before the first tick; 1.2);
      optionally ``gains()`` (``"K"`` = [k_p, k_d] of eq. 13 and its ``"poles"``, one row
      per driven coordinate) and ``gains_table(gains)``, as the observer's (1.3);
    * ``Reference``: ``__init__(params, context)``, ``at(t) -> ReferenceSample`` (eq. 14),
      optionally ``sample(times)`` (many times at once); ``PhaseReference`` (1.2), a
      reference of the state: ``at_state(t, q, v) -> ReferenceSample``, asked every tick
      with the estimate, ``reset()`` at a run's start, ``at(t)`` its nominal motion;
    * ``Transport``: ``__init__(params, context, plant=None)``, the lifecycle ``configure`` /
      ``activate`` / ``deactivate`` / ``cleanup`` with the hooks ``on_configure``,
      ``on_activate``, ``on_deactivate``, ``on_cleanup``, ``on_safe_stop``, the states of
      ``TransportState``; ``read(deadline=None) -> Measurement`` and ``write(u)``, which check
      that the transport is active, count the reads since activation (``reads``) and stamp
      the k-th with ``t = k T``, then call the backend's hooks ``on_read(t, deadline) ->
      Measurement`` and ``on_write(u)`` (1.3; ``deadline``: a paced read's
      ``time.perf_counter()`` limit, ``answer_by(until, deadline)`` how long to wait for an
      answer on the transport's clock); ``counters`` (``Counters``); its ``kind`` (1.3),
      ``SIMULATOR`` (run by simulate, compare, tune --check, sweep, gait check) or ``DEVICE``
      (run by hil and bench --transport; the default); ``provides`` (1.3: the sensor channels
      its measurements carry, ``JOINT_POSITIONS`` by default); its clock:
      ``allowed_clocks()`` (the default first, of ``Clock``), ``clock`` (the one it runs on),
      ``use_clock(name)``; a lockstep backend waits for an answer at most
      ``LIVENESS_TIMEOUT_S`` before its link is lost; ``missed_limit(max_missed, period)`` and
      ``check_max_missed(value)`` (1.3) are the ``max_missed`` watchdog of a link (the periods
      of 10 ms by default). A backend that simulates the robot says so with the classmethod
      ``needs_plant(params)`` and is built with ``plant``, a ``SimulatedRobot`` (1.3: ``n``,
      ``t``, ``q``, ``v``, ``tip_forces``, ``tip_positions``, ``step(u, duration, dt)``,
      ``stable_at(dt)``, ``max_stable_step()``). ``start_emulator()`` (1.3) starts a device's emulator on its
      own (``biped-adrc emulate``; the base raises ``TransportError``). ``LinkLost`` ends a
      run with a safe stop, ``PlantDiverged`` as 'diverged', ``PlantFell`` as 'fell' (all
      ``RunEnded``); ``TransportError`` is a transport that cannot start;
    * ``Tuner``: ``__init__(params, context)``, ``design() -> Design``; optionally
      ``certify(H, L, K, f0) -> dict | None`` (the method's certificate of given gains for
      per-coordinate disturbance bounds: what ``tune --check`` compares with the simulated
      closed loop); ``progress`` is a callable the command line sets, to be called with the
      fraction done during long searches.
- A plugin class sets ``Params`` to a frozen dataclass; each field's ``metadata`` may carry
  ``"help"`` and ``"unit"`` (shown by ``biped-adrc plugins --describe`` and in
  docs/config-reference.md). An optional ``validate()`` raising ``ValueError`` is run after
  the scenario table has filled the fields. ``build_params`` and ``describe_params`` are
  the helpers the framework itself uses.
- The data types ``Measurement``, ``Estimate``, ``ReferenceSample`` and ``Design``: their
  fields (float64 arrays in the robot's declared coordinate order, SI units, radians);
  ``Estimate.y`` (1.2) is the measurement the tick corrected it to. A measurement carries
  its sensor channels by name (1.3): ``Measurement.q`` is ``JOINT_POSITIONS``,
  ``Measurement.sensors`` the others (a dict, or None), ``Measurement.channels`` all of
  them; its ground truth (``true_q``, ``true_v``, ``tip_forces``, ``tip_positions`` (1.3):
  the log's, for the metrics) is no channel and reaches no observer.
- ``Context``: its fields ``nominal``, ``actuated``, ``input_gain``, ``period``, ``seed``,
  ``base_dir``, ``extras`` and the properties ``n`` and ``m``. Of ``context.nominal`` (the
  controller's robot model) the attributes ``n``, ``names`` and ``tip_names`` and the
  methods ``mass_matrix(q)``, ``bias(q, v)`` and ``gravity_forces(q)`` (declared order); of
  ``context.input_gain`` the method ``at(q) -> (g, g_aa^-1)`` (g(q) of eq. 5, n x m) and the
  attributes ``kind`` and ``b0``. ``context.nominal.model``/``.data`` (Pinocchio's, in its
  own joint order) are usable but not part of the contract. The context holds no ground
  truth: the simulated robot reaches only a transport whose ``needs_plant`` is true.
- The errors ``UserError``, ``ConfigError(message, where)``, ``ModelError``,
  ``DesignError``: raising one from a plugin gives the user one line and exit status 2.
- Pole placement (1.3), the tools of eq. (15) every built-in design uses: ``chain(order)``
  (the integrator chain (A, b, c)), ``bandwidth_poles(w, count)``, ``observer_gains(poles)``
  ([h1, h2, l0..lp] of eq. 12 by Ackermann on the dual pair), ``controller_gains(poles)``
  ([k_p, k_d]) and ``check_hurwitz(M, what)`` (a DesignError naming ``what`` when not).
- Linear forms (1.4), optional: ``Observer.linear_form()`` giving a ``LinearObserverForm`` (an
  update that is one product on a buffer the observer owns) or None, and
  ``Controller.linear_form()`` giving a ``StackedLawForm`` (eq. 13 as one product on stacked
  vectors) or None. Where both are given, g is
  M^-1 on every coordinate and the saturation is the element-wise one, the tick runs as one
  compiled call with the same numbers; a form must describe exactly what ``update`` /
  ``compute`` would do, and None (the default) keeps the Python methods.
- ``ENTRY_POINT_GROUPS``: kind -> entry-point group (``biped_adrc.observers``,
  ``biped_adrc.controllers``, ``biped_adrc.references``, ``biped_adrc.transports``,
  ``biped_adrc.tuners``); a plugin is found by its entry-point name in its kind's group.

Everything else under ``biped_adrc`` (the loop, the plant, the built-in plugins, the
command line's internals) may change between minor versions.

Deprecated in 1.1, working until 2.0 with a DeprecationWarning: ``Transport.free_running``
(read ``clock``; a subclass that sets it gets ``allowed_clocks() = (Clock.FREE,)``),
``Transport.wait_limit`` (the deadline is ``read``'s argument; a ``read(self)`` without one
is still called, without it), ``Context.plant`` (always None: see ``Transport.plant``).

Deprecated in 1.3, working until 2.0 with a DeprecationWarning when the class is defined: a
transport that overrides ``read`` or ``write`` itself (checking its own state and stamping
its own time, as 1.2 taught) still runs as before; override ``on_read`` / ``on_write``.
"""

from __future__ import annotations

from .core.channels import JOINT_POSITIONS
from .core.clock import LIVENESS_TIMEOUT_S, Clock
from .core.context import Context
from .core.controller import Controller
from .core.errors import ConfigError, DesignError, ModelError, UserError
from .core.gains import bandwidth_poles, chain, check_hurwitz, controller_gains, observer_gains
from .core.linear_forms import LinearObserverForm, StackedLawForm
from .core.observer import Observer
from .core.outcomes import PlantDiverged, PlantFell, RunEnded
from .core.params import build as build_params
from .core.params import describe as describe_params
from .core.reference import PhaseReference, Reference
from .core.registry import KINDS as ENTRY_POINT_GROUPS
from .core.transport import (DEVICE, SIMULATOR, Counters, LinkLost, SimulatedRobot, Transport, TransportError,
                             check_max_missed, missed_limit)
from .core.transport import State as TransportState
from .core.tuner import Design, Tuner
from .core.types import Estimate, Measurement, ReferenceSample

#: The version of this contract (semantic versioning): a plugin may require ``API_VERSION[0] == 1``.
API_VERSION = (1, 4)

__all__ = [
    "API_VERSION",
    # plugin base classes, one per kind
    "Observer", "Controller", "Reference", "Transport", "Tuner", "PhaseReference",
    # the transport's kind, lifecycle, link, clock and channels
    "SIMULATOR", "DEVICE", "TransportState", "Counters", "TransportError", "Clock", "LIVENESS_TIMEOUT_S",
    "missed_limit", "check_max_missed", "JOINT_POSITIONS", "SimulatedRobot",
    # what ends a run early
    "RunEnded", "LinkLost", "PlantDiverged", "PlantFell",
    # the values that flow around the loop
    "Measurement", "Estimate", "ReferenceSample", "Design",
    # what an observer and a law may declare so that the tick runs compiled (1.4)
    "LinearObserverForm", "StackedLawForm",
    # what every plugin is built with
    "Context",
    # parameter dataclasses
    "build_params", "describe_params",
    # user-facing errors
    "UserError", "ConfigError", "ModelError", "DesignError",
    # gains by pole placement: Ackermann's formula (eq. 15) on the integrator chains (1.3)
    "chain", "bandwidth_poles", "observer_gains", "controller_gains", "check_hurwitz",
    # where plugins are registered
    "ENTRY_POINT_GROUPS",
]
