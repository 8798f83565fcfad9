"""Tuner plugin interface: design observer and controller gains, with a certificate."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from . import params, registry
from .context import Context


@dataclass
class Design:
    """Per-coordinate gains (n rows): H = [h1, h2], L = [l0..lp], K = [k_p, k_d], plus
    whatever certificate the method provides (bounds, matrices, solver status)."""

    method: str
    H: np.ndarray
    L: np.ndarray
    K: np.ndarray
    certificate: dict = field(default_factory=dict)


def _silent(fraction: float) -> None:
    pass


class Tuner(ABC):
    Params: type

    def __init__(self, params, context: Context):
        self.params = params
        self.context = context
        self.progress: Callable[[float], None] = _silent   # the app sets a progress bar here

    @abstractmethod
    def design(self) -> Design:
        """Return gains for every coordinate of the context's robot."""

    def certify(self, H, L, K, f0) -> dict | None:
        """The method's certificate of given per-coordinate gains for per-coordinate bounds
        |f~_i|^2 <= f0[i] (Assumption 1 with f1 = 0): a dict with 'tracking_bound' and
        'systems', one per coordinate; None when the method certifies nothing."""
        return None


def gains_from_scenario(config: dict, fields: set) -> dict:
    """The gains being certified: the scenario's own GPI order and bandwidths (for the keys
    of ``fields`` a tuner has)."""
    out = {}
    obs, ctl = config.get("observer", {}), config.get("controller", {})
    if obs.get("name") == "gpi":
        if "order" in obs and "order" in fields:
            out["order"] = obs["order"]
        if isinstance(obs.get("bandwidth"), (int, float)) and "observer_bandwidth" in fields:
            out["observer_bandwidth"] = float(obs["bandwidth"])
    if ctl.get("name") == "adrc" and isinstance(ctl.get("bandwidth"), (int, float)) and "controller_bandwidth" in fields:
        out["controller_bandwidth"] = float(ctl["bandwidth"])
    return out


def make_tuner(scenario, context: Context, method: str | None = None, extra: dict | None = None):
    """(tuner, its name): ``method`` (default: [tuning] name, else ackermann) with the
    scenario's [tuning] table when it names that method, over the defaults the scenario's
    own gains give, and ``extra`` keys on top."""
    table = dict(scenario.config.get("tuning", {}))
    method = method or table.get("name") or "ackermann"
    if table.get("name", method) != method:
        table = {}
    table.pop("name", None)
    cls = registry.load("tuner", method, "--method")
    fields = {row["name"] for row in params.describe(cls.Params)}
    table = {**gains_from_scenario(scenario.config, fields), **table, **(extra or {})}
    return cls(params.build(cls.Params, table, f"{scenario.source}: [tuning]"), context), method
