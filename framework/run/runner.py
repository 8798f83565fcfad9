"""A scenario run as the command line runs it: built, run on its transport's clock, and
summarised. The one place where ``simulate``, ``compare``, ``hil`` and ``bench --transport``
meet, so that each of them only parses and prints.

A realtime run is paced (framework/core/loop.py) and its result carries the pacer's report
(achieved rate, period jitter, missed deadlines) and the VM's steal time over the run;
every run's result carries the transport's counters and the safe stop, if one ended it.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

from ..analysis import metrics
from ..core import loop
from ..core.clock import Clock
from ..core.logs.runlog import RunLog
from ..core.realtime import EMULATOR_PRIORITY, LOOP_PRIORITY, Pacer, realtime_priority, steal_ms_since, steal_seconds
from .scenario import Experiment, Scenario, build


@dataclass
class Run:
    exp: Experiment
    log: RunLog
    metrics: dict               # metrics.summarize of the log
    result: dict                # the metrics, the clock, the timing and the counters above

    @property
    def label(self) -> str:
        return run_label(self.exp.names["observer"], self.exp.names["controller"])


def run_label(observer: str, controller: str) -> str:
    """How runs are named everywhere (tables, logs, figures, views): ``gpi+adrc``."""
    return f"{observer}+{controller}"


def take_realtime_priority() -> int | None:
    """SCHED_FIFO for this process (and the emulators it starts from now on, which inherit
    EMULATOR_PRIORITY); the priority the loop takes once they run, or None (with a warning
    saying why) when the system refuses."""
    why = realtime_priority(EMULATOR_PRIORITY)
    if why is None:
        return LOOP_PRIORITY
    warnings.warn(f"real-time priority: {why}; running at normal priority")
    return None


def run_scenario(scenario: Scenario, observer: str | None = None, controller: str | None = None, *,
                 progress=None, log_path=None, hooks=(), realtime: bool = False) -> Run:
    """Build ``scenario`` (``observer``/``controller``: other plugins than its main ones, with
    their [observers.NAME] / [controllers.NAME] tables) and run it. ``realtime``: under the
    SCHED_FIFO policy, the loop one priority above the emulators it starts."""
    priority = take_realtime_priority() if realtime else None
    exp = build(scenario, observer=observer, controller=controller)
    paced = exp.transport.clock is Clock.REALTIME
    pacer = Pacer(exp.context.period, priority=priority) if paced else None
    stolen = steal_seconds() if paced else None
    log = loop.run(exp, progress=progress, log_path=log_path, hooks=hooks, pacer=pacer)
    # The plant's tips stand in where the log has no tip positions (a simulator of API 1.2).
    summary = metrics.summarize(log, tips=exp.plant_robot.tip_positions)
    result = dict(summary)
    result["clock"] = str(exp.transport.clock)
    result["rate_hz"] = 1.0 / exp.context.period
    if pacer is not None:
        result.update(pacer.report())
        result["steal_ms"] = steal_ms_since(stolen)
    result.update(exp.transport.counters.as_dict())
    stops = [e for e in log.events if e["kind"] == "safe_stop"]
    result["safe_stop"] = {"t": stops[0]["t"], "why": stops[0]["detail"]} if stops else None
    return Run(exp, log, summary, result)


def actuation_note(exp: Experiment) -> str:
    """One line saying which coordinates the run drives (the paper's virtual base, or joints)."""
    if exp.actuation_mode == "paper" and len(exp.plant_robot.base_index):
        base = ", ".join(exp.plant_robot.names[i] for i in exp.plant_robot.base_index)
        return (f"actuation 'paper': all coordinates are driven, the base ({base}) by a virtual "
                "actuation, as the paper's g(x_a) in R^{n x n} assumes")
    return f"actuation '{exp.actuation_mode}': driven coordinates {[exp.plant_robot.names[i] for i in exp.context.actuated]}"


def physics_note(exp: Experiment) -> str:
    """Which physics step the simulated robot runs (``[contact] step = "auto"``: the compiled
    one where it can be built), or '' when there is no choice or no simulated robot."""
    return exp.plant.contact.step_note if exp.plant is not None else ""


def run_note(exp: Experiment) -> str:
    """The header of a run: the actuation and the physics step, '; '-joined."""
    return "; ".join(n for n in (actuation_note(exp), physics_note(exp)) if n)


def start_emulator(scenario: Scenario):
    """The emulator of the scenario's transport (e.g. the serial backend with ``emulate``: a
    board on a pty), started on the scenario's plant with the transport's own settings
    (calibration, motor, baud, clock) -- the same one ``hil --emulate`` and ``bench
    --transport`` run behind their transport. Stop it with ``stop()``."""
    return build(scenario).transport.start_emulator()
