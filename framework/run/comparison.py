"""The paper's comparison (section 8) on one scenario: GPI+ADRC against the super-twisting
differentiator with the same controller and with a PID, and Levant's high-order
sliding-mode differentiator with ADRC -- plus any other observer with ADRC.

Each run is a :func:`runner.run_scenario` of the scenario with that observer and
controller (their parameters from [observers.NAME] / [controllers.NAME]); then every
observer is replayed on the GPI+ADRC run, so their estimation errors also compare on one
trajectory (the paper's Fig. 2 view).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from ..analysis import replay
from ..core.logs.runlog import RunLog
from .runner import Run, run_label, run_note, run_scenario
from .scenario import Scenario, build

RUNS = (("gpi", "adrc"), ("st", "adrc"), ("st", "pid"), ("hosm", "adrc"))


@dataclass
class Comparison:
    runs: dict[str, Run] = field(default_factory=dict)          # label -> run, in the order run
    shared: dict[str, float] = field(default_factory=dict)      # observer -> estimation bound on gpi+adrc's run
    note: str = ""                                             # the actuation and physics, runner.run_note

    @property
    def logs(self) -> dict[str, RunLog]:
        return {label: run.log for label, run in self.runs.items()}

    @property
    def results(self) -> dict[str, dict]:
        """label -> metrics.summarize of the run."""
        return {label: run.metrics for label, run in self.runs.items()}


def compare(scenario: Scenario, runs=RUNS, progress: Callable[[str], Callable] | None = None,
            log_path: Callable[[str], str] | None = None) -> Comparison:
    """Run each (observer, controller) of ``runs``; ``progress(label)`` gives each run's
    progress callback, ``log_path(label)`` its log file (None: none)."""
    out = Comparison()
    for obs, ctl in runs:
        label = run_label(obs, ctl)
        run = run_scenario(scenario, obs, ctl, progress=progress(label) if progress else None,
                           log_path=log_path(label) if log_path else None)
        out.runs[label] = run
        out.note = run_note(run.exp)
    base = out.runs.get(run_label(*runs[0]))
    if base is not None:
        out.shared = shared_trajectory(scenario, base.log, runs)
    return out


def shared_trajectory(scenario: Scenario, log: RunLog, runs=RUNS) -> dict[str, float]:
    """Each observer of the comparison replayed on one closed-loop run (the paper's Fig. 2 view)."""
    out = {}
    for obs in dict.fromkeys(o for o, _ in runs):
        exp = build(scenario, observer=obs)
        q_hat, v_hat = replay.replay(exp.observer, log, exp.context)
        out[obs] = replay.estimation_bound(log, q_hat, v_hat)
    return out
