"""Touchdowns in a run's contact forces: a tip's normal force rising above ``on`` after having
been below ``off`` (the gap between the two keeps a compliant floor's chatter from counting).
The walking metrics (metrics.py) and the view's footprints (visual/footprints.py) both count
them, each on its own scale of force."""

from __future__ import annotations

import numpy as np


def touchdowns(normal: np.ndarray, on: float, off: float, standing: bool = True) -> list[tuple[int, int]]:
    """(row, tip) of every touchdown in ``normal`` ((N, k) normal forces), in time order. A NaN
    decides nothing (the tip stays as it was). ``standing``: a tip above ``off`` at the first
    row stands from the start, and its loading is no touchdown; else every tip starts lifted,
    and one loaded at the first row touches down there."""
    f = np.asarray(normal, dtype=float)
    if f.ndim != 2 or not len(f):
        return []
    mark = np.where(f > on, 1, np.where(f < off, -1, 0))
    mark[~np.isfinite(f)] = 0
    before = np.where(np.nan_to_num(f[0]) > off, 1, -1) if standing else np.full(f.shape[1], -1)
    mark = np.vstack([before, mark])
    ticks = np.arange(len(mark))[:, None]
    last = np.maximum.accumulate(np.where(mark != 0, ticks, 0), axis=0)    # each row's last decided row
    state = np.take_along_axis(mark, last, axis=0)
    row, tip = np.nonzero((state[1:] == 1) & (state[:-1] == -1))
    order = np.lexsort((tip, row))
    return [(int(row[i]), int(tip[i])) for i in order]
