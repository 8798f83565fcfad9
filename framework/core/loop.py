"""The one control loop. Simulation and hardware differ only in the transport and its clock.

    for k in 0 .. N:
        (realtime: wait for the deadline t0 + k T)
        tick.run(k, deadline)     # read, observer (eq. 12), reference, law (eq. 13), saturation, write, record
        hooks                     # e.g. the live meshcat view

The transport says its clock (framework/core/clock.py): a ``realtime`` transport is always paced
(realtime.Pacer; each read bounded by a deadline 0.75 T after the tick's), a ``free`` or
``lockstep`` one never reads a clock. A run ended early by a RunEnded outcome (a lost link:
safe stop; a diverged simulation) keeps its log up to then.
"""

from __future__ import annotations

import inspect
from contextlib import nullcontext
from typing import Callable, Iterable, Protocol

from .clock import Clock
from .logs import FLUSH_TICKS, FLUSH_TICKS_PACED, open_writer
from .logs.meta import run_meta
from .logs.runlog import RunLog
from .outcomes import RunEnded
from .realtime import Pacer, collector_paused
from .reference_schedule import BLOCK_TICKS, BLOCK_TICKS_PACED, schedule_of
from .tick import Tick, predicted  # noqa: F401  (predicted: the loop's NaN rule, re-exported)


class TickHook(Protocol):
    """Told of the run before its first tick (``on_start``, optional: the experiment and its
    log's meta) and called after every tick with the tick's values (e.g. visual.live.LiveView)."""

    def on_tick(self, k: int, meas, tick: Tick) -> None: ...


def run(exp, duration: float | None = None, progress: Callable[[float], None] | None = None,
        log_path=None, hooks: Iterable[TickHook] = (), pacer: Pacer | None = None,
        priority: int | None = None) -> RunLog:
    """Run ``exp`` (a scenario.Experiment) for ``duration`` seconds and return its log.

    A realtime transport is paced by ``pacer`` (a realtime.Pacer, e.g. to read its report
    afterwards) or by one made here at SCHED_FIFO ``priority`` (None: the normal policy);
    giving a pacer for a free or lockstep transport is an error. ``log_path`` (.mcap or
    .npz) also writes the log to a file as the run goes, from the moment the transport is
    active (a transport that cannot start leaves no file), flushed every logs.FLUSH_TICKS
    ticks (paced: every FLUSH_TICKS_PACED, so that a flush fits in the slack of one period)
    and closed however the run ends (an exception is recorded as an 'aborted' event, then
    raised). ``progress(fraction)`` is told how far the run is every 50 ticks and, last, how
    far it got (1.0 when it completed); then, however the run ends, its ``close()`` if it has one.
    """
    ctx = exp.context
    clock = exp.transport.clock
    if clock is Clock.REALTIME:
        pacer = pacer if pacer is not None else Pacer(ctx.period, priority=priority)
    elif pacer is not None:
        raise ValueError(f"a {clock} transport is not paced: the loop reads no clock for it")
    duration = ctx.extras["duration"] if duration is None else duration
    ticks = int(round(duration / ctx.period))
    log = RunLog(ticks + 1, ctx.n, ctx.m, len(ctx.nominal.tip_names), meta=run_meta(exp))
    hooks = tuple(hooks)
    try:
        for hook in hooks:
            if hasattr(hook, "on_start"):
                hook.on_start(exp, log.meta)
        with collector_paused() if pacer is not None else nullcontext(), exp.transport:
            flush = None
            if log_path is not None:
                counters = getattr(exp.transport, "counters", None)
                log.stream_to(open_writer(log_path, log.meta, log.columns),
                              counters.as_dict if counters is not None else None)
                flush = log.flush
            _ticks(exp, log, ticks, progress, pacer, flush, hooks)
        if progress is not None:
            progress(log.size / (ticks + 1))
    except BaseException as exc:
        log.event(log["t"][-1] if log.size else 0.0, "aborted", f"{type(exc).__name__}: {exc}")
        raise
    finally:
        log.close()
        if hasattr(progress, "close"):
            progress.close()
    return log


def _ticks(exp, log: RunLog, ticks: int, progress, pacer, flush, hooks) -> None:
    """The ticks, the transport open."""
    ctx, transport = exp.context, exp.transport
    paced = pacer is not None
    schedule = schedule_of(exp.reference, ctx.period, BLOCK_TICKS_PACED if paced else BLOCK_TICKS)
    exp.controller.reset()
    tick = Tick(ctx, exp.observer, exp.controller, schedule, exp.saturation, read=_reader(transport),
                write=transport.write, record=log.append, event=log.event, keep=bool(hooks))
    run = tick.run
    every = FLUSH_TICKS_PACED if paced else FLUSH_TICKS
    k = 0
    try:
        for k in range(ticks + 1):
            deadline = None
            if paced:
                pacer.wait(k)
                deadline = pacer.read_by(k)
            meas = run(k, deadline)
            for hook in hooks:
                hook.on_tick(k, meas, tick)
            if flush is not None and k % every == every - 1:
                flush()
            if progress is not None and k % 50 == 0:
                progress(k / (ticks + 1))
    except RunEnded as exc:
        if exc.safe_stop:
            transport.safe_stop()
        log.event(k * ctx.period, exc.status, str(exc))           # at the tick it ended in


def _reader(transport) -> Callable:
    """``transport.read`` as ``read(deadline)``; a plugin written against API 1.0, whose read
    takes no deadline, is called without one."""
    try:
        takes_deadline = len(inspect.signature(transport.read).parameters) >= 1
    except (TypeError, ValueError):
        takes_deadline = True
    if takes_deadline:
        return transport.read
    read = transport.read
    return lambda deadline: read()
