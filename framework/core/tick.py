"""One control tick, the only one: what the loop runs every period, what ``bench`` times and
what ``replay`` feeds other observers with.

    meas = read(deadline)                            # positions only (output feedback)
           (an observer that needs more channels: observer.sense(t, meas.sensors))
    y    = meas.q, a NaN coordinate predicted from the estimate (predicted)
    est  = observer.update(t, y, g(y_prev) u_prev)   # eq. (12), fed the *applied* input
    ref  = schedule.at_tick(k)                       # eq. (14) on the loop's t_k = k T
           (a PhaseReference: schedule.at_state(k, est), from the estimate)
    u    = saturation(controller.compute(t, est, ref, g_aa(y)^-1))   # eq. (13); always saturated
           (with a known command delay of L = observer.lead_ticks periods, from est.ahead and
           schedule.at_tick(k + L): the state and reference of the time the command acts)
    write(u); record(t, meas.q, est, ref, u_cmd, u, meas, flags)

A coordinate the transport could not read (NaN) is replaced by the position the estimate
predicts, so the observer carries on by its own model; the transports' ``max_missed``
watchdogs turn a silence of several periods into a lost link. The first measurement has no
estimate to predict from: a NaN there is a lost link.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from .channels import needs_more
from .controller import Controller
from .logs.runlog import FLAG_NAN_MEASUREMENT
from .outcomes import LinkLost
from .types import Estimate, Measurement


def predicted(est: Estimate, gu: np.ndarray, dt: float) -> np.ndarray:
    """The position the estimate predicts ``dt`` later: q^ + dt v^ + dt^2/2 (rho^ + g u), the
    model of eq. (10) (without rho^, to first order).

    It stands in for a missing measurement: the observer's innovation is then nearly zero, so
    it carries on by its own model instead of correcting towards a stale sample. A held sample
    reads as the robot having stopped; through a high-gain observer one such period costs
    ~10 times the tracking error of a run without it (tests/test_loop.py).
    """
    q = est.q + dt * est.v
    return q if est.rho is None else q + (0.5 * dt * dt) * (est.rho + gu)


class Tick:
    """``run(k, deadline=None) -> Measurement`` runs tick k (module docstring).

    ``read(deadline)`` gives the measurement, ``write(u)`` applies the saturated command
    (None: nothing to apply, as in a replay), ``record(t, y, est, ref, u_cmd, u, meas, flags)``
    keeps the tick (RunLog.append; None: nothing kept), ``event(t, kind, detail)`` notes a NaN
    measurement (RunLog.event). With ``keep``, after a tick ``est``, ``ref``, ``u_cmd`` and
    ``u`` hold its values (for per-tick hooks).
    """

    def __init__(self, context, observer, controller, schedule, saturation, read: Callable,
                 write: Callable | None = None, record: Callable | None = None, event: Callable | None = None,
                 keep: bool = False):
        self.context = context
        self.est = self.ref = self.u_cmd = None
        self.kernel = None
        self.u = np.zeros(context.m)
        self.run = self._compile(observer, controller, schedule, saturation, read, write, record,
                                 event or (lambda t, kind, detail: None), keep)

    def _compile(self, observer, controller, schedule, saturation, read, write, record, event, keep):
        """The tick as one closure over bound methods: the body runs every period, and a
        closure's cells cost less than an object's attributes."""
        gain_at = self.context.input_gain.at
        update, reset = observer.update, observer.reset
        if needs_more(observer):
            read = _sensing(read, observer.sense)
        if getattr(schedule, "needs_state", False):            # a PhaseReference: from the estimate
            at_state = schedule.at_state
            at_tick = None
        else:
            at_tick = schedule.at_tick
        compute, saturate, saturated = controller.compute, saturation.apply, controller.saturated
        lead = observer.lead_ticks
        gu = np.zeros(self.context.n)
        est, t_prev = None, 0.0
        tick = self

        def step(k: int, meas: Measurement) -> Measurement:
            nonlocal gu, est, t_prev
            t, y = meas.t, meas.q
            flags = 0
            # The sum is finite when every entry is (a rare overflow only costs the full check).
            if not math.isfinite(sum(y.tolist())):
                bad = ~np.isfinite(y)
                if bad.any():
                    if est is None:
                        raise LinkLost(f"first measurement at t={t:.3f}s is not finite")
                    y = np.where(bad, predicted(est, gu, t - t_prev), y)
                    flags = FLAG_NAN_MEASUREMENT
                    event(t, "nan_measurement", f"coordinates {np.flatnonzero(bad).tolist()} predicted from the estimate")
            t_prev = t
            est = reset(t, y) if est is None else update(t, y, gu)
            est.y = y
            g, g_inv = gain_at(y)
            if at_tick is None:
                ref = at_state(k, est)
                u_cmd = compute(t, est.ahead, at_state(k + lead, est.ahead), g_inv) if lead else compute(t, est, ref, g_inv)
            else:
                ref = at_tick(k)
                u_cmd = compute(t, est.ahead, at_tick(k + lead), g_inv) if lead else compute(t, est, ref, g_inv)
            u = saturate(u_cmd)
            saturated(u)
            if write is not None:
                write(u)
            gu = g.dot(u)
            if record is not None:
                record(t, meas.q, est, ref, u_cmd, u, meas, flags)
            if keep:
                tick.est, tick.ref, tick.u_cmd, tick.u = est, ref, u_cmd, u
            return meas

        def run(k: int, deadline: float | None = None) -> Measurement:
            return step(k, read(deadline))

        kernel = self._kernel(observer, controller, saturation, at_tick is not None and not lead and not needs_more(observer))
        tick.kernel = kernel                   # kept alive with the tick (None: the Python tick)
        if kernel is None:
            return run
        # The compiled tick (model/tick_kernel.py): the same numbers as ``step``, which still runs
        # the first tick (the observer's reset) and any tick with a coordinate missing.
        gu_slot = kernel.observer_form.buffer[kernel.observer_form.gu]
        k_y, k_ref, k_x, k_ucmd, k_u, k_gu, k_run = kernel.y, kernel.ref, kernel.x, kernel.u_cmd, kernel.u, kernel.gu, kernel.run
        n = self.context.n

        def run_compiled(k: int, deadline: float | None = None) -> Measurement:
            nonlocal gu, est, t_prev
            meas = read(deadline)
            t, y = meas.t, meas.q
            ref = at_tick(k)
            k_y[...] = y
            k_ref[...] = ref.stacked
            if est is None or k_run():
                step(k, meas)
                gu_slot[...] = gu              # the input the next compiled update is fed
                return meas
            t_prev = t
            x = k_x.copy()
            est = Estimate(x[:n], x[n:2 * n], x[2 * n:3 * n], x[:3 * n])
            est.y = y
            u_cmd, u, gu = k_ucmd.copy(), k_u.copy(), k_gu.copy()
            if write is not None:
                write(u)
            if record is not None:
                record(t, meas.q, est, ref, u_cmd, u, meas, 0)
            if keep:
                tick.est, tick.ref, tick.u_cmd, tick.u = est, ref, u_cmd, u
            return meas

        return run_compiled

    def _kernel(self, observer, controller, saturation, plain: bool):
        """The compiled tick for this pair (the input gain's ``compiled_tick``), or None: where
        the tick is ``plain`` (a reference by the tick, no command lead, no further sensors), the
        law keeps no anti-windup and both declare their linear forms (API 1.4) for the methods
        they run."""
        compiled = getattr(self.context.input_gain, "compiled_tick", None)
        if (compiled is None or not plain or type(controller).saturated is not Controller.saturated
                or not _form_describes(observer, "update") or not _form_describes(controller, "compute")):
            return None
        return compiled(observer.linear_form(), controller.linear_form(), saturation)


def _form_describes(plugin, method: str) -> bool:
    """Whether ``plugin.linear_form`` is the form of the ``method`` it runs: both from the same
    class, and the method not replaced on the instance (a subclass that overrides ``update``
    alone, or a patched ``compute``, runs in Python)."""
    if method in getattr(plugin, "__dict__", {}):
        return False
    owner = {name: next(c for c in type(plugin).__mro__ if name in vars(c)) for name in ("linear_form", method)}
    return owner["linear_form"] is owner[method]


def _sensing(read: Callable, sense: Callable) -> Callable:
    """``read`` that also gives an observer each measurement's further channels."""
    def read_and_sense(deadline):
        meas = read(deadline)
        sense(meas.t, meas.sensors)
        return meas
    return read_and_sense
