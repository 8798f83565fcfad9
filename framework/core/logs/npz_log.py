"""NPZ run logs: plain numpy arrays for a finished run, chunks while it runs.

Finished (the writer was closed): an ordinary ``np.savez_compressed`` archive,
``np.load(path)["q_hat"]`` is the (N, n) array; ``meta``, ``events`` and
``transport_counters`` are JSON strings (``json.loads(str(z["meta"]))``).

While running: an append-only zip (zip_append.py) of ``meta.json`` ({"format", "meta",
"columns"}), then per chunk of at least MIN_ROWS rows ``rows_000001.npy`` (one structured
array, a field per RunLog array) and ``flush_000001.json`` ({"events": new events,
"counters": the last sample or null}).
Closing consolidates the chunks into the finished form (written beside it and renamed over
it, so a kill during that step leaves the chunked file). The reader takes both forms.
"""

from __future__ import annotations

import io
import json
import os
import struct
import zipfile
from pathlib import Path

import numpy as np

from biped_adrc.core.errors import ConfigError

from .encoding import dumps
from .formats import FORMAT, writing
from .zip_append import MAX_MEMBERS, AppendOnlyZip, scan

_ZIP_END = b"PK\x05\x06"
_CHUNKED_FIRST = b"meta.json"         # the first member of the chunked form
_LOCAL_HEADER = 30
# Rows per chunk at least: two members per chunk keep the central directory, rewritten at
# every commit, small (a paced run hands over 10 rows at a time).
MIN_ROWS = 100


class NpzLogWriter:
    def __init__(self, path, meta: dict, columns: dict):
        self.path = Path(path)
        self._meta, self._columns = meta, columns
        self._dtype = np.dtype([(key, np.dtype(c["dtype"]), tuple(c["shape"])) for key, c in columns.items()])
        self._blocks: list[dict] = []        # every row block written, for the consolidation
        self._events: list[dict] = []
        self._counters: list[dict] = []
        self._held: list[tuple[dict, list, dict | None]] = []   # not yet in the file (zip full)
        self._flushes = 0
        with writing(path):
            self._file = open(self.path, "wb", buffering=0)
        self._zip = AppendOnlyZip(self._file)
        self._zip.add("meta.json", dumps({"format": FORMAT, "meta": meta, "columns": columns}).encode())
        self._commit()

    def write(self, rows: dict, events: list, counters: dict | None) -> None:
        """One flush: the rows since the last flush, new events, a counters sample."""
        rows = {k: np.array(v) for k, v in rows.items()}
        self._blocks.append(rows)
        self._events += events
        if counters is not None:
            self._counters.append(counters)
        self._held.append((rows, events, counters))
        held = sum(len(r["t"]) for r, _, _ in self._held)
        if held < MIN_ROWS or self._zip.members + 2 > MAX_MEMBERS:
            return                           # wait for more rows (or, zip full, for close())
        block = _concat([r for r, _, _ in self._held], self._columns)
        record = np.empty(len(block["t"]), self._dtype)
        for key in self._columns:
            record[key] = block[key]
        self._flushes += 1
        buf = io.BytesIO()
        np.lib.format.write_array(buf, record, allow_pickle=False)
        self._zip.add(f"rows_{self._flushes:06d}.npy", buf.getvalue())
        new_events = [e for _, ev, _ in self._held for e in ev]
        samples = [c for _, _, c in self._held if c is not None]
        self._zip.add(f"flush_{self._flushes:06d}.json",
                      dumps({"events": new_events, "counters": samples[-1] if samples else None}).encode())
        self._held = []
        self._commit()

    def _commit(self) -> None:
        with writing(self.path):
            self._zip.commit()

    def close(self, status: str) -> None:
        """Replace the chunks by plain arrays (the finished form)."""
        self._file.close()
        arrays = _concat(self._blocks, self._columns)
        meta = {**self._meta, "complete": True, "status": status}
        tmp = self.path.with_name(self.path.name + ".closing")
        with writing(self.path):
            with open(tmp, "wb") as f:
                np.savez_compressed(f, **arrays, meta=dumps(meta), events=dumps(self._events),
                                    transport_counters=dumps(self._counters))
            os.replace(tmp, self.path)

    def abandon(self) -> None:
        """Stop writing; the file keeps its last flush."""
        self._file.close()


def _concat(blocks: list[dict], columns: dict) -> dict:
    out = {}
    for key, c in columns.items():
        parts = [b[key] for b in blocks]
        out[key] = np.concatenate(parts) if parts else np.empty((0, *c["shape"]), np.dtype(c["dtype"]))
    return out


def read_npz(path) -> tuple[dict, dict, list, list]:
    """(arrays, meta, events, counters) of an NPZ log in either form."""
    where = str(path)
    data = Path(path).read_bytes()
    if data[30:30 + len(_CHUNKED_FIRST)] == _CHUNKED_FIRST and data[26:28] == struct.pack("<H", len(_CHUNKED_FIRST)):
        return _read_chunked(data, where)
    # numpy puts no zip comment: the end record closes the file.
    if data[-22:-18] != _ZIP_END:
        raise ConfigError(f"truncated NPZ log: the zip end record is missing (the file ends at byte {len(data)})",
                          where)
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as z:
            names = set(z.namelist())
    except (zipfile.BadZipFile, ValueError) as exc:
        raise ConfigError(f"damaged NPZ log ({exc})", where) from None
    if "meta.npy" not in names:
        raise ConfigError("an NPZ archive but not a run log (no 'meta' array); expected a run log written by --log",
                          where)
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            events = json.loads(str(z["events"])) if "events" in z.files else []
            counters = json.loads(str(z["transport_counters"])) if "transport_counters" in z.files else []
            arrays = {k: z[k] for k in z.files if k not in ("meta", "events", "transport_counters")}
    except (zipfile.BadZipFile, OSError, EOFError, ValueError, KeyError) as exc:
        raise ConfigError(f"damaged NPZ log ({type(exc).__name__}: {exc})", where) from None
    meta.setdefault("complete", True)
    return arrays, meta, events, counters


def _read_chunked(data: bytes, where: str):
    """The flushes of a run that did not close its log; a flush cut while written is dropped."""
    try:
        members, whole, closed = scan(data)
    except ValueError as exc:
        raise ConfigError(f"damaged NPZ log ({exc})", where) from None
    if not members:
        raise ConfigError(f"truncated NPZ log: cut at byte {len(data)} inside its meta", where)
    head = json.loads(members[0][1])
    if head.get("format") != FORMAT:
        raise ConfigError(f"unknown NPZ log format {head.get('format')!r}; expected {FORMAT!r}", where)
    meta, columns = head["meta"], head["columns"]
    blocks, events, counters = [], [], []
    pairs = members[1:]
    if len(pairs) % 2:                       # a rows member whose flush record was cut
        whole -= _LOCAL_HEADER + len(pairs[-1][0]) + len(pairs[-1][1])
        pairs = pairs[:-1]
    try:
        for (rows_name, rows), (_, extra) in zip(pairs[::2], pairs[1::2]):
            record = np.load(io.BytesIO(rows), allow_pickle=False)
            blocks.append({key: record[key] for key in columns})
            extra = json.loads(extra)
            events += extra["events"]
            if extra["counters"] is not None:
                counters.append(extra["counters"])
    except (ValueError, KeyError, EOFError) as exc:
        raise ConfigError(f"damaged NPZ log ({type(exc).__name__}: {exc})", where) from None
    arrays = _concat(blocks, columns)
    dropped = 0 if closed else len(data) - whole
    return arrays, {**meta, "complete": False, "dropped_bytes": dropped}, events, counters
