"""Run logs on disk: MCAP (Foxglove, the mcap library) and NPZ (numpy). See docs/logs.md.

- ``open_writer(path, meta, columns)``: the format is the extension, ``.mcap`` or ``.npz``
  (anything else: a one-line ConfigError listing both). The loop hands the writer the rows
  of every flush (``write(rows, events, counters)``, every FLUSH_TICKS ticks, or
  FLUSH_TICKS_PACED on a paced hardware run, and at the end)
  and closes it however the run ends (``close(status)``: 'completed', 'safe_stop',
  'diverged' or 'aborted' for an exception); after each flush the file is readable.
- ``open_log(path) -> RunLog``: the format is the file's first bytes, not its name. Every
  array comes back with the values, shape and dtype it had (NaN included); ``meta`` is the
  run's meta plus ``complete`` (True when the writer was closed) and ``status``.

A run that died (killed, crashed) reads as the flushes it completed: ``meta["complete"]``
is False, ``meta["status"]`` is 'incomplete' and the last event, of kind 'incomplete', says
where the log ends. A kill can land inside a flush's write and leave a cut tail; that tail
is dropped and counted (``meta["dropped_bytes"]``), never an error. A file whose writer
finished it (an MCAP marked 'written', a plain NPZ) but which has lost bytes is truncated:
a ConfigError. So is every other damage, each naming the file and what is wrong: an empty
file, a CRC or JSON that does not check, a file of another kind (PNG, text, ...: said so),
an MCAP/NPZ that is not a run log, a file cut before its meta was whole.
"""

from __future__ import annotations

from .formats import EXTENSIONS, format_for_writing, format_of_content

FLUSH_TICKS = 100          # free-running (simulation): the loop flushes every 100 ticks
FLUSH_TICKS_PACED = 10     # paced (hardware): small flushes, each well inside one period's slack


def open_writer(path, meta: dict, columns: dict):
    """A log writer for ``path`` (parents created); ``columns``: RunLog.columns."""
    from pathlib import Path

    from biped_adrc.core.errors import ConfigError
    kind = format_for_writing(path)
    try:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"cannot create the log's folder ({exc.strerror})", str(path)) from None
    if kind == "mcap":
        from .mcap_log import McapLogWriter
        return McapLogWriter(path, meta, columns)
    from .npz_log import NpzLogWriter
    return NpzLogWriter(path, meta, columns)


def open_log(path):
    """The RunLog stored in ``path`` (MCAP or NPZ, finished or cut at a flush)."""
    from biped_adrc.logs.runlog import RunLog
    if format_of_content(path) == "mcap":
        from .mcap_log import read_mcap as read
    else:
        from .npz_log import read_npz as read
    arrays, meta, events, counters = read(path)
    if not meta["complete"]:
        t_end = float(arrays["t"][-1]) if len(arrays["t"]) else 0.0
        meta["status"] = "incomplete"
        dropped = meta.get("dropped_bytes", 0)
        events.append({"t": t_end, "kind": "incomplete",
                       "detail": f"the log ends at t={t_end:.3f} s: the run stopped without closing it"
                                 + (f"; the last {dropped} bytes, a flush cut while being written, were dropped"
                                    if dropped else "")})
    return RunLog.from_arrays(arrays, meta, events, counters)


__all__ = ["EXTENSIONS", "FLUSH_TICKS", "FLUSH_TICKS_PACED", "open_log", "open_writer"]
