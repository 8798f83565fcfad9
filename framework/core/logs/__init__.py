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

from .files import EXTENSIONS, FLUSH_TICKS, FLUSH_TICKS_PACED, open_writer, read_log
from .runlog import RunLog, open_log

__all__ = ["EXTENSIONS", "FLUSH_TICKS", "FLUSH_TICKS_PACED", "RunLog", "open_log", "open_writer", "read_log"]
