"""A run log's file, by format: a writer for a path (the format its extension), the stored
arrays, meta and events of a file (the format its first bytes). See the package's docstring.

The MCAP format needs the ``mcap`` package (extra ``[logs]``); NPZ needs numpy alone, so
the MCAP module is imported only when an MCAP file is written or read.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import ConfigError
from ..extras import optional_module
from .formats import EXTENSIONS, format_for_writing, format_of_content
from .npz_log import NpzLogWriter, read_npz

FLUSH_TICKS = 100          # free-running (simulation): the loop flushes every 100 ticks
FLUSH_TICKS_PACED = 10     # paced (hardware): small flushes, each well inside one period's slack

__all__ = ["EXTENSIONS", "FLUSH_TICKS", "FLUSH_TICKS_PACED", "open_writer", "read_log"]


def _mcap():
    return optional_module("biped_adrc.core.logs.mcap_log", "an MCAP log")


def open_writer(path, meta: dict, columns: dict):
    """A log writer for ``path`` (parents created); ``columns``: RunLog.columns."""
    kind = format_for_writing(path)
    try:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"cannot create the log's folder ({exc.strerror})", str(path)) from None
    if kind == "mcap":
        return _mcap().McapLogWriter(path, meta, columns)
    return NpzLogWriter(path, meta, columns)


def read_log(path) -> tuple[dict, dict, list, list]:
    """(arrays, meta, events, counters) stored in ``path`` (MCAP or NPZ, finished or cut at a
    flush); a log its process never closed gets status 'incomplete' and an event saying so."""
    read = _mcap().read_mcap if format_of_content(path) == "mcap" else read_npz
    arrays, meta, events, counters = read(path)
    if not meta["complete"]:
        t_end = float(arrays["t"][-1]) if len(arrays["t"]) else 0.0
        meta["status"] = "incomplete"
        dropped = meta.get("dropped_bytes", 0)
        events.append({"t": t_end, "kind": "incomplete",
                       "detail": f"the log ends at t={t_end:.3f} s: the run stopped without closing it"
                                 + (f"; the last {dropped} bytes, a flush cut while being written, were dropped"
                                    if dropped else "")})
    return arrays, meta, events, counters
