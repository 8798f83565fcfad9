"""biped-adrc: output-feedback active disturbance rejection control of biped robots.

The framework in layers, each importing only those below it (docs/architecture.md; an
import-linter contract in CI holds them):

    api                       the plugin authoring surface (the face)
    bench                     what `biped-adrc bench` measures
    sweep | hzd               robustness studies; gaits on the joints alone
    visual                    meshcat
    report                    figures and pages of runs
    run                       scenarios, runs, comparisons
    analysis                  what a run's log says
    model                     the robot and the world it is simulated in
    core                      the loop and its contracts (types, params, registry, plugin bases)
    logs                      the record of a run, on disk

It never imports a plugin: plugins are found by name through entry points
(:mod:`biped_adrc.core.registry`).

The modules that lived at this package's top level before 0.2 are still importable by
their old names (``biped_adrc.scenario``, ``biped_adrc.metrics``, ...), with a
DeprecationWarning, until 0.3 (CHANGELOG.md lists where each one went).
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import warnings

__version__ = "0.2.0"

#: Old module -> where it lives now (under biped_adrc); removed in REMOVED_IN.
MOVED = {
    "types": "core.types", "errors": "core.errors", "clock": "core.clock", "outcomes": "core.outcomes",
    "params": "core.params", "registry": "core.registry", "toml": "core.toml", "realtime": "core.realtime",
    "reference_schedule": "core.reference_schedule", "tick": "core.tick", "loop": "core.loop",
    "context": "core.context", "gains": "core.gains", "build_cache": "core.build_cache",
    "stderr_capture": "core.stderr_capture", "observer": "core.observer", "controller": "core.controller",
    "reference": "core.reference", "transport": "core.transport", "tuner": "core.tuner",
    "logs": "core.logs", "runlog": "core.logs.runlog",
    "robot": "model.robot", "plant": "model.plant", "contact": "model.contact", "input_gain": "model.input_gain",
    "limits": "model.limits", "perturbation": "model.perturbation", "push": "model.push", "fall": "model.fall",
    "motor": "model.actuators.dc_motor", "bench.mujoco_twin": "model.mjcf",
    "metrics": "analysis.metrics", "slip": "analysis.slip", "touchdowns": "analysis.touchdowns",
    "replay": "analysis.replay", "certificate_check": "analysis.certificate_check",
    "noise_floor": "analysis.noise_floor", "disturbance": "analysis.disturbance",
    "scenario": "run.scenario", "runner": "run.runner", "comparison": "run.comparison",
    "figures": "report.figures", "palette": "report.palette", "stick_figure": "report.stick_figure",
}
REMOVED_IN = "0.3"


class _MovedModules(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Imports an old name (or anything under it) as the module at its new place: the same
    module object under both names, so classes and state are never duplicated."""

    def find_spec(self, fullname, path=None, target=None):
        new = moved_to(fullname)
        return None if new is None else importlib.util.spec_from_loader(fullname, self)

    def create_module(self, spec):
        new = moved_to(spec.name)
        warnings.warn(f"{spec.name} moved to {new} in biped-adrc 0.2; the old name goes in {REMOVED_IN}",
                      DeprecationWarning, stacklevel=4)
        return importlib.import_module(new)

    def exec_module(self, module) -> None:
        pass                                   # the module at its new place is already executed


def moved_to(fullname: str) -> str | None:
    """The new name of an old module name (or of a module under an old package), else None."""
    if not fullname.startswith(__name__ + "."):
        return None
    rest = fullname[len(__name__) + 1:]
    for old, new in MOVED.items():
        if rest == old or rest.startswith(old + "."):
            return f"{__name__}.{new}{rest[len(old):]}"
    return None


if not any(isinstance(f, _MovedModules) for f in sys.meta_path):
    sys.meta_path.insert(0, _MovedModules())
