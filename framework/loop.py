"""The one control loop. Simulation and hardware differ only in the transport.

    y  = transport.read()                      # positions only (output feedback)
    xh = observer.update(y, g(y_prev) u_prev)  # eq. (12), fed the *applied* input
    u  = controller.compute(t, xh, ref(t_k))   # eq. (13), PID, or a plugin; ReferenceSchedule
    u  = saturation.apply(u)                   # always; this is what the observer sees next
    transport.write(u)

A coordinate the transport could not read (NaN) is replaced by the position the estimate
predicts (``predicted``), so the loop carries on by the observer's model; the transports'
own ``max_missed`` watchdogs turn a silence of several periods into a lost link.
"""

from __future__ import annotations

import math
from contextlib import nullcontext
from typing import Callable

import numpy as np

from .logs import FLUSH_TICKS, FLUSH_TICKS_PACED, open_writer
from .logs.meta import run_meta
from .plant import PlantDiverged
from .realtime import collector_paused
from .reference_schedule import BLOCK_TICKS, BLOCK_TICKS_PACED, ReferenceSchedule
from .runlog import FLAG_NAN_MEASUREMENT, RunLog
from .transport import LinkLost


def run(exp, duration: float | None = None, progress: Callable[[float], None] | None = None,
        pacer=None, log_path=None) -> RunLog:
    """Run ``exp`` (a scenario.Experiment) for ``duration`` seconds and return its log.

    ``pacer`` (hardware runs) is called before each tick to wait for its deadline (and, if it
    has ``read_by(k)``, sets the transport's read_by: realtime.Pacer); the simulator is
    free-running. A lost link ends the run with a safe stop, a simulation
    that blows up ends it as 'diverged'; either way the log keeps everything up to then.
    ``log_path`` (.mcap or .npz) also writes the log to a file as the run goes, flushed every
    logs.FLUSH_TICKS ticks (paced: every FLUSH_TICKS_PACED, so that a flush fits in the slack
    of one period) and closed however the run ends (an exception is recorded as an
    'aborted' event, then raised).
    """
    ctx = exp.context
    duration = ctx.extras["duration"] if duration is None else duration
    ticks = int(round(duration / ctx.period))
    log = RunLog(ticks + 1, ctx.n, ctx.m, len(ctx.nominal.tip_names), meta=run_meta(exp))
    flush = None
    if log_path is not None:
        counters = getattr(exp.transport, "counters", None)
        log.stream_to(open_writer(log_path, log.meta, log.columns),
                      counters.as_dict if counters is not None else None)
        flush = log.flush
    try:
        with collector_paused() if pacer is not None else nullcontext():
            _ticks(exp, log, ticks, progress, pacer, flush)
    except BaseException as exc:
        log.event(log["t"][-1] if log.size else 0.0, "aborted", f"{type(exc).__name__}: {exc}")
        raise
    finally:
        log.close()
    if progress is not None:
        progress(1.0)
    return log


def predicted(est, gu: np.ndarray, dt: float) -> np.ndarray:
    """The position the estimate predicts ``dt`` later: q^ + dt v^ + dt^2/2 (rho^ + g u), the
    model of eq. (10) (without rho^, to first order).

    It stands in for a missing measurement: the observer's innovation is then nearly zero, so
    it carries on by its own model instead of correcting towards a stale sample. A held sample
    reads as the robot having stopped; through a high-gain observer one such period costs
    ~10 times the tracking error of a run without it (tests/test_loop.py).
    """
    q = est.q + dt * est.v
    return q if est.rho is None else q + (0.5 * dt * dt) * (est.rho + gu)


def _ticks(exp, log: RunLog, ticks: int, progress, pacer, flush) -> None:
    ctx = exp.context
    transport, observer, controller, reference = exp.transport, exp.observer, exp.controller, exp.reference
    gain, sat = ctx.input_gain, exp.saturation
    n, m = ctx.n, ctx.m
    u = np.zeros(m)
    gu = np.zeros(n)
    est, t_prev = None, 0.0
    schedule = ReferenceSchedule(reference, ctx.period, BLOCK_TICKS if pacer is None else BLOCK_TICKS_PACED)
    controller.reset()
    # Bound once: the loop body runs every period.
    read, write, update, reference_at_tick = transport.read, transport.write, observer.update, schedule.at_tick
    gain_at, compute, saturate, saturated, record = gain.at, controller.compute, sat.apply, controller.saturated, log.append
    every = FLUSH_TICKS if pacer is None else FLUSH_TICKS_PACED
    read_by = getattr(pacer, "read_by", None)      # Pacer.read_by: a read never delays the next tick
    with transport:
        try:
            for k in range(ticks + 1):
                if pacer is not None:
                    pacer.wait(k)
                    if read_by is not None:
                        transport.read_by = read_by(k)
                meas = read()
                t, y = meas.t, meas.q
                flags = 0
                # The sum is finite when every entry is (a rare overflow only costs the full check).
                if not math.isfinite(sum(y.tolist())):
                    bad = ~np.isfinite(y)
                    if bad.any():
                        if k == 0:
                            raise LinkLost(f"first measurement at t={t:.3f}s is not finite")
                        y = np.where(bad, predicted(est, gu, t - t_prev), y)
                        flags |= FLAG_NAN_MEASUREMENT
                        log.event(t, "nan_measurement", f"coordinates {np.flatnonzero(bad).tolist()} predicted from the estimate")
                t_prev = t
                est = observer.reset(t, y) if k == 0 else update(t, y, gu)
                # The reference runs on the loop's schedule t_k = k T, not on the measured time.
                ref = reference_at_tick(k)
                g, g_inv = gain_at(y)
                u_cmd = compute(t, est, ref, g_inv)
                u = saturate(u_cmd)
                saturated(u)
                write(u)
                gu = g.dot(u)
                record(t, meas.q, est, ref, u_cmd, u, meas, flags)
                if flush is not None and k % every == every - 1:
                    flush()
                if progress is not None and k % 50 == 0:
                    progress(k / ticks if ticks else 1.0)
        except LinkLost as exc:
            transport.safe_stop()
            log.event(log["t"][-1] if log.size else 0.0, "safe_stop", str(exc))
        except PlantDiverged as exc:
            # The closed loop drove the simulated robot to infinity: a result, not a crash.
            log.event(log["t"][-1] if log.size else 0.0, "diverged", str(exc))
