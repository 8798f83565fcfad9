"""What an observer and a law may declare of themselves so that the tick can run compiled.

An observer whose update is one product on a buffer it owns (eq. 12 sampled, as ``gpi``'s ZOH
update is) and a law that is eq. (13) on stacked vectors can be run by one compiled call a tick
(model/tick_kernel.py), bit for bit what their Python methods give (tests/test_tick_kernel.py).
Both are optional (``Observer.linear_form``, ``Controller.linear_form``): a plugin without them,
or returning None, runs in Python as always.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LinearObserverForm:
    """x+ = M w, with w = [x; y_prev; y; g u] the observer's own buffer: the tick writes y (and
    y_prev, where M reads it) and g u into w, x+ into w's first ``states`` entries; x's first 3n
    entries are (q^, v^, rho0^) (``Estimate.stacked``)."""

    matrix: np.ndarray          # M, (states, len(buffer)), C-contiguous
    buffer: np.ndarray          # w, float64, contiguous: the observer's state between ticks
    y: slice
    y_prev: slice | None        # None: M does not read y_prev
    gu: slice
    states: int


@dataclass(frozen=True)
class StackedLawForm:
    """u = g_aa^-1 E (x_s - x*_s): eq. (13) on the stacked estimate and reference
    (``ReferenceSample.stacked``), E = [-K_p, -K_d, -I] on the driven rows."""

    E: np.ndarray               # (m, 3n), C-contiguous
