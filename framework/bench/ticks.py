"""The control tick timed: the loop's own Tick (framework/core/tick.py) replayed on the
measurements of a real run -- the compiled tick where the pair declares its linear forms
(model/tick_kernel.py), as in the loop -- against the bare Pinocchio + numpy calls a Python
tick cannot avoid, and the paper scenario end to end.

``bare_samples`` is a floor, not a model of the tick: each compiled operation the tick's
arithmetic needs, called once, with the same kernels the tick uses and no Python between
them. Counted: M(q) by CRBA with the gather that makes it full and symmetric (CRBA fills one
triangle), its inverse g = M^-1 (eq. 13), the observer's one state-update product (eq. 12),
the control law's product g^-1 nu (eq. 13) and g u for the observer, and a tick's share of
the reference's cubics (eq. 14), which the loop evaluates for a block of ticks in one batched
product (ReferenceSchedule; the tick is timed with its share of the block's evaluation too).
Not counted: the NaN check of the measurement, element-wise vector arithmetic (the error
terms of eq. 13, the saturation clip, the hold-interval feed-forward), the reference's leg
geometry for y0*, index permutations and the allocation of result objects -- work a
compiled tick would fold into the products above.
"""

from __future__ import annotations

import functools
import time

import numpy as np
import pinocchio as pin

from biped_adrc.core import loop
from biped_adrc.core.reference_schedule import BLOCK_TICKS, ReferenceSchedule
from biped_adrc.core.tick import Tick
from biped_adrc.core.types import Measurement
from biped_adrc.model.input_gain import inverse
from biped_adrc.run.scenario import build


def scenario_run(scenario):
    """One whole run of ``scenario``, built anew: (wall time in s, the experiment, its log)."""
    exp = build(scenario)
    s = time.perf_counter()
    log = loop.run(exp)
    return time.perf_counter() - s, exp, log


def tick_samples(exp, log, repeat: int) -> tuple[np.ndarray, bool]:
    """(each tick's wall time in ns, whether it ran compiled): the loop's Tick fed the recorded
    measurements (no write, no record). Its reference comes from a ReferenceSchedule as in the loop; each block's
    evaluation is timed on its own and spread evenly over the block's ticks. The first tick
    (the observer's reset) is not timed."""
    ctx = exp.context
    t, y = log["t"], log["y"]
    readings = [Measurement(float(t[k]), y[k]) for k in range(len(t))]
    samples = []
    clock = time.perf_counter_ns
    for _ in range(repeat):
        schedule = ReferenceSchedule(exp.reference, ctx.period, BLOCK_TICKS)
        exp.controller.reset()
        # read(deadline) is next(readings, None): the recorded measurements, one a tick, through
        # a C call as cheap as a transport's would be.
        tick = Tick(ctx, exp.observer, exp.controller, schedule, exp.saturation,
                    read=functools.partial(next, iter(readings)))
        run = tick.run
        share = 0.0
        for k in range(len(readings)):
            if k % BLOCK_TICKS == 0:
                s = clock()
                schedule.fill(k)
                share = (clock() - s) / BLOCK_TICKS
            s = clock()
            run(k)
            if k:
                samples.append(clock() - s + share)
    return np.asarray(samples, dtype=float), tick.kernel is not None


def bare_samples(exp, log, repeat: int) -> np.ndarray:
    """The floor of a tick (module docstring), ns: CRBA and its symmetrising gather, the
    inverse g = M^-1, the observer's product, the law's g^-1 nu and g u, and a share of the
    reference's batched cubic (one product for BLOCK_TICKS ticks, spread over them)."""
    robot = exp.context.nominal
    model, data = robot.model, robot.data
    n = robot.n
    perm = robot.from_pin(np.arange(n))                 # declared -> Pinocchio index
    full = (np.minimum.outer(perm, perm) * n + np.maximum.outer(perm, perm)).astype(np.intp)
    states = (getattr(exp.observer.params, "order", 2) + 3) * n
    observer = np.full((states, states + 3 * n), 1e-3)   # eq. (12) discretised: [x; y_prev; y; gu] -> x
    w = np.zeros(states + 3 * n)
    cubics = np.full((BLOCK_TICKS + 1, 3 * n, 4), 0.1)   # (q*, v*, s(x*)) in (1, s, s^2, s^3), a block
    monomials = np.ones((BLOCK_TICKS + 1, 4, 1))
    y = log["y"]
    samples = []
    clock = time.perf_counter_ns
    for _ in range(repeat):
        for k in range(1, len(y)):
            if (k - 1) % BLOCK_TICKS == 0:
                s = clock()
                np.matmul(cubics, monomials)
                share = (clock() - s) / BLOCK_TICKS
            q = y[k]
            s = clock()
            M = pin.crba(model, data, q).ravel()[full]
            Mi = inverse(M)
            observer.dot(w)
            u = M.dot(q)
            Mi.dot(u)
            samples.append(clock() - s + share)
    return np.asarray(samples, dtype=float)
