"""The tuner of a scenario (`biped-adrc tune`, a sweep's certificates, `bench --tuners`).

The method is the one asked for, else the scenario's ``[tuning] name``, else Ackermann's
(eq. 15); its parameters are that table's when it names the method, over a starting point
taken from the gains the run's observer and controller declare (their ``gains()``): the
extension order p of the observer's L, and the bandwidths where the poles were placed by one
(all observer poles at -w_o, both controller poles at -w_c).
"""

from __future__ import annotations

from ..core import params, registry
from ..core.gains import common_bandwidth, declared_gains


def starting_point(observer, controller, fields: set) -> dict:
    """The tuner keys of ``fields`` that the run's own gains fix."""
    obs, ctl = declared_gains(observer), declared_gains(controller)
    found = {"order": obs["L"].shape[1] - 1 if "L" in obs else None,
             "observer_bandwidth": common_bandwidth(obs.get("poles")),
             "controller_bandwidth": common_bandwidth(ctl.get("poles"))}
    return {key: value for key, value in found.items() if key in fields and value is not None}


def make_tuner(scenario, exp, method: str | None = None, extra: dict | None = None):
    """(tuner, its name) for ``scenario`` as built in ``exp`` (a scenario.Experiment):
    ``method`` with the [tuning] table when it names that method, over the starting point
    the run's gains give, and ``extra`` keys on top."""
    table = dict(scenario.config.get("tuning", {}))
    method = method or table.get("name") or "ackermann"
    if table.get("name", method) != method:
        table = {}
    table.pop("name", None)
    cls = registry.load("tuner", method, "--method")
    fields = {row["name"] for row in params.describe(cls.Params)}
    table = {**starting_point(exp.observer, exp.controller, fields), **table, **(extra or {})}
    return cls(params.build(cls.Params, table, f"{scenario.source}: [tuning]"), exp.context), method
