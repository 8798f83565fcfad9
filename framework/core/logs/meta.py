"""What a run log records about its run: coordinates, plugins, scenario, seed, version and
the observer and controller gains as the plugins actually hold them.

The gains are read from the plugin objects, not recomputed: a plugin's ``params`` (the
dataclass the scenario filled) and the named gains it declares (``gains()``, API 1.3: GPI's
H, L and poles of eq. 12, ADRC's K and poles of eq. 13, ...). A plugin written for API 1.2,
which declares none, has whichever of the attributes of GAIN_ATTRIBUTES it holds recorded
instead (until API 2.0).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ... import __version__
from ..gains import declared_gains
from .encoding import normalized

GAIN_ATTRIBUTES = ("gains_per_coordinate", "error_poles", "kp", "ki", "kd", "k1", "k2")


def plugin_gains(plugin) -> dict:
    """``{"class", "params", <gain name>: list}``; complex values as {"real", "imag"}."""
    params = getattr(plugin, "params", None)
    out = {"class": f"{type(plugin).__module__}.{type(plugin).__qualname__}",
           "params": dataclasses.asdict(params) if dataclasses.is_dataclass(params) else None}
    gains = declared_gains(plugin) or {name: getattr(plugin, name) for name in GAIN_ATTRIBUTES
                                       if getattr(plugin, name, None) is not None}
    for name, value in gains.items():
        a = np.asarray(value)
        if a.dtype.kind == "c":
            out[name] = {"real": a.real.tolist(), "imag": a.imag.tolist()}
        elif a.dtype.kind in "fiu":
            out[name] = a.astype(float).tolist()
    return out


def run_meta(exp) -> dict:
    """The meta of a RunLog for the experiment ``exp`` (a scenario.Experiment), JSON-normal."""
    ctx = exp.context
    return normalized({
        "coordinates": list(ctx.nominal.names), "actuated": ctx.actuated.tolist(),
        "tips": list(ctx.nominal.tip_names),
        "plugins": exp.names, "actuation_mode": exp.actuation_mode, "period": ctx.period,
        "seed": ctx.seed, "version": __version__,
        "reference_cycle_s": exp.reference.cycle, "mass_kg": exp.plant_robot.total_mass(),
        "gains": {"observer": plugin_gains(exp.observer), "controller": plugin_gains(exp.controller)},
        "scenario_source": exp.scenario.source, "scenario": exp.scenario.config})
