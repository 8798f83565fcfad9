"""Tuner plugin interface: design observer and controller gains, with a certificate."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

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
