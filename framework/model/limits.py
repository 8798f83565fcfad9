"""Saturation of every controller output: always applied, whatever the controller asks."""

from __future__ import annotations

import math

import numpy as np

from ..core.errors import ConfigError

try:
    # The ufunc behind np.clip, without its wrapper's argument handling (a third of the cost
    # of the two calls np.minimum(np.maximum(...)) it equals here, bit for bit).
    from numpy._core.umath import clip as _clip
except ImportError:  # pragma: no cover - numpy < 2
    def _clip(u, lower, upper):
        return np.minimum(np.maximum(u, lower), upper)


class Saturation:
    """|u_i| <= limit_i, element-wise; NaN commands become zero (a safe command)."""

    def __init__(self, limit, m: int, where: str = "[actuation] limit"):
        lim = np.broadcast_to(np.asarray(limit, dtype=float), (m,)).copy() if np.ndim(limit) == 0 \
            else np.asarray(limit, dtype=float)
        if lim.shape != (m,):
            raise ConfigError(f"needs one value or {m} values (one per actuated coordinate), got {len(lim)}", where)
        if not np.all(lim > 0) or not np.all(np.isfinite(lim)):
            raise ConfigError(f"every limit must be positive and finite, got {lim.tolist()}", where)
        self.limit = lim
        self._lower = -lim

    def apply(self, u: np.ndarray) -> np.ndarray:
        """A new array: u clipped to the limits, non-finite entries replaced by zero."""
        if u.__class__ is not np.ndarray:            # a list, say: a controller plugin's own business
            u = np.asarray(u, dtype=float)
        # The sum is finite when every entry is (a rare overflow only costs the careful path).
        if not math.isfinite(sum(u.tolist())):
            u = np.where(np.isfinite(u), u, 0.0)
        return _clip(u, self._lower, self.limit)
