"""MCAP run logs: JSON messages with jsonschema schemas, one channel per topic (schemas.py).

Layout: header; metadata "biped_adrc.run" ({"format", "state", "meta", "columns"}, the last
two JSON); per flush one zstd chunk with that flush's messages (log_time = the tick's time
in ns, sequence = the tick's index) and its message indexes; on close a metadata record
"biped_adrc.end" ({"status", "rows"}), the summary and the footer, after which "state" is
overwritten in place from "writing" to "written".

What a flush produces reaches the file in one write call, so after any flush the file is
an MCAP prefix ending on a record boundary: mcap's NonSeekingReader and Foxglove stream it,
and read_mcap takes it as a run that died. A kill inside that write leaves a cut record at
the end, which read_mcap drops (meta "dropped_bytes") while "state" is "writing"; once it is
"written", a file that does not end with its footer is a truncated copy: an error.
"""

from __future__ import annotations

import io
import json
import os
import struct
from contextlib import closing
from pathlib import Path

import numpy as np
from mcap.exceptions import EndOfFile
from mcap.records import Channel, Footer, Message, Metadata
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from biped_adrc import __version__
from biped_adrc.core.errors import ConfigError

from . import schemas
from .encoding import dumps, encode_payloads, to_array
from .formats import FORMAT, MCAP_MAGIC, writing

RUN_METADATA, END_METADATA = "biped_adrc.run", "biped_adrc.end"
# The run metadata's "state" is written as WRITING and overwritten in place by WRITTEN once the
# file is finished: a file without its end is then a cut copy, not a run that died.
WRITING, WRITTEN = b"writing", b"written"


def _prefixed(text: bytes) -> bytes:
    return struct.pack("<I", len(text)) + text


_STATE_KEY = _prefixed(b"state")
_NO_CHUNK_LIMIT = 1 << 62          # chunks end at flushes, never in between
_FOOTER = 0x02                     # the footer record's opcode


def _ns(t: float) -> int:
    """A message's log_time: ``t`` (s) in ns, never before 0."""
    return max(0, int(round(t * 1e9)))


class _BatchedFile:
    """The writer's output: bytes gather in memory and reach the file in one write per flush."""

    def __init__(self, f):
        self._f, self._parts, self._size = f, [], 0

    def write(self, data) -> int:
        self._parts.append(bytes(data))
        self._size += len(data)
        return len(data)

    def tell(self) -> int:
        return self._size

    def flush(self) -> None:
        view = memoryview(b"".join(self._parts))
        self._parts = []
        while view:
            view = view[self._f.write(view):]

    def pending_since(self, offset: int) -> bytes:
        """The not yet flushed bytes from file offset ``offset`` on."""
        return b"".join(self._parts)[offset - self._size:] if offset < self._size else b""

    def patch(self, offset: int, data: bytes) -> None:
        """Overwrite bytes already in the file (same length: no record moves)."""
        os.pwrite(self._f.fileno(), data, offset)

    def close(self) -> None:
        self._f.close()


class McapLogWriter:
    def __init__(self, path, meta: dict, columns: dict):
        self.path = Path(path)
        self._columns = columns
        self._names = meta["coordinates"]
        with writing(path):
            self._out = _BatchedFile(open(self.path, "wb", buffering=0))
        self._mcap = Writer(self._out, chunk_size=_NO_CHUNK_LIMIT, compression=CompressionType.ZSTD)
        self._mcap.start(profile="", library=f"biped-adrc {__version__}")
        self._channels = {}
        for topic in schemas.TICK_TOPICS:
            self._channels[topic] = self._channel(topic, schemas.tick_schema(topic, columns, self._names))
        self._channels[schemas.EVENTS_TOPIC] = self._channel(schemas.EVENTS_TOPIC, schemas.EVENT_SCHEMA)
        self._mcap.flush()
        before = self._out.tell()
        self._mcap.add_metadata(RUN_METADATA, {"format": FORMAT, "state": WRITING.decode(), "meta": dumps(meta),
                                               "columns": dumps(columns)})
        record = self._out.pending_since(before)
        self._state_at = before + record.index(_STATE_KEY + _prefixed(WRITING)) + len(_STATE_KEY) + 4
        self._rows = 0
        self._flush()

    def _channel(self, topic: str, schema: dict) -> int:
        sid = self._mcap.register_schema(schema["title"], "jsonschema", schemas.encoded(schema))
        return self._mcap.register_channel(topic, "json", sid)

    def write(self, rows: dict, events: list, counters: dict | None) -> None:
        """One flush: the rows since the last flush, new events, a counters sample."""
        count = len(rows["t"])
        t = rows["t"]
        stamps = [_ns(x) for x in t.tolist()]
        per_topic = []
        for topic, (_, fields) in schemas.TICK_TOPICS.items():
            payloads = encode_payloads({"t": t, **{f: rows[key] for f, key in fields.items()}}, count)
            per_topic.append((self._channels[topic], payloads))
        add = self._mcap.add_message
        for r in range(count):
            stamp, seq = stamps[r], self._rows + r
            for channel, payloads in per_topic:
                add(channel, stamp, payloads[r], stamp, seq)
        self._rows += count
        for ev in events:
            stamp = _ns(ev["t"])
            add(self._channels[schemas.EVENTS_TOPIC], stamp, dumps(ev).encode(), stamp)
        if counters is not None:
            if schemas.COUNTERS_TOPIC not in self._channels:
                names = [k for k in counters if k != "t"]
                self._channels[schemas.COUNTERS_TOPIC] = self._channel(schemas.COUNTERS_TOPIC,
                                                                      schemas.counters_schema(names))
            stamp = _ns(counters["t"])
            add(self._channels[schemas.COUNTERS_TOPIC], stamp, dumps(counters).encode(), stamp)
        self._flush()

    def _flush(self) -> None:
        with writing(self.path):
            self._mcap.flush()

    def close(self, status: str) -> None:
        with writing(self.path), closing(self._out):
            self._mcap.add_metadata(END_METADATA, {"status": status, "rows": str(self._rows)})
            self._mcap.finish()
            self._out.flush()
            self._out.patch(self._state_at, WRITTEN)     # from here on, a cut file is a damaged one

    def abandon(self) -> None:
        self._out.close()


def _whole_records(data: bytes) -> tuple[int, bool]:
    """(end of the last whole record, whether the file ends with its footer and magic).

    A record is an opcode (1 byte), a length (8) and that many bytes."""
    pos, size = len(MCAP_MAGIC), len(data)
    while pos + 9 <= size:
        (length,) = struct.unpack_from("<Q", data, pos + 1)
        end = pos + 9 + length
        if end > size:
            break
        footer = data[pos] == _FOOTER
        pos = end
        if footer and data[pos:] == MCAP_MAGIC:
            return pos + len(MCAP_MAGIC), True
    return pos, False


def read_mcap(path) -> tuple[dict, dict, list, list]:
    """(arrays, meta, events, counters) of an MCAP log: finished, or the flushes a run that
    died completed (a flush cut while being written is dropped; meta "dropped_bytes")."""
    where = str(path)
    data = Path(path).read_bytes()
    whole, finished = _whole_records(data)
    topics, run, end = {}, None, None
    fields: dict[str, list] = {}
    events, counters = [], []
    try:
        for record in _records(data[:whole]):
            if isinstance(record, Channel):
                topics[record.id] = record.topic
            elif isinstance(record, Metadata):
                if record.name == RUN_METADATA:
                    run = record.metadata
                elif record.name == END_METADATA:
                    end = record.metadata
            elif isinstance(record, Message):
                topic = topics.get(record.channel_id)
                body = json.loads(record.data)
                if topic in schemas.TICK_TOPICS:
                    for name, value in body.items():
                        fields.setdefault(f"{topic}:{name}", []).append(value)
                elif topic == schemas.EVENTS_TOPIC:
                    events.append(body)
                elif topic == schemas.COUNTERS_TOPIC:
                    counters.append(body)
    except Exception as exc:    # whole records that do not parse: damage (CRC, zstd, JSON)
        raise ConfigError(f"damaged MCAP log ({type(exc).__name__}: {exc})", where) from None
    if run is None:
        if whole < len(data):
            raise ConfigError(f"truncated MCAP log: cut at byte {len(data)} before its run metadata", where)
        raise ConfigError("an MCAP file but not a run log (no 'biped_adrc.run' metadata); "
                          "expected a run log written by --log", where)
    if run.get("format") != FORMAT:
        raise ConfigError(f"unknown MCAP log format {run.get('format')!r}; expected {FORMAT!r}", where)
    if run.get("state") == WRITTEN.decode() and not finished:
        raise ConfigError(f"truncated MCAP log: the file was finished by its writer but ends at byte {len(data)}"
                          + (f", inside the record at byte {whole}" if whole < len(data) else ", before its footer"),
                          where)
    meta, columns = json.loads(run["meta"]), json.loads(run["columns"])
    arrays = {}
    try:
        for topic, (_, topic_fields) in schemas.TICK_TOPICS.items():
            for name, key in (("t", "t"), *topic_fields.items()):
                if key not in columns:
                    continue                       # a column of a later version than the log's
                values = fields.get(f"{topic}:{name}", [])
                if key == "t" and "t" in arrays:
                    if not np.array_equal(to_array(values, "<f8", []), arrays["t"]):
                        raise ValueError(f"{topic} is not on the ticks of /measurement")
                    continue
                arrays[key] = to_array(values, columns[key]["dtype"], columns[key]["shape"])
    except ValueError as exc:
        raise ConfigError(f"damaged MCAP log ({exc})", where) from None
    if end is not None:
        if int(end["rows"]) != len(arrays["t"]):
            raise ConfigError(f"damaged MCAP log ({len(arrays['t'])} ticks, the end record says {end['rows']})", where)
        meta = {**meta, "complete": True, "status": end["status"]}
    else:
        meta = {**meta, "complete": False, "dropped_bytes": len(data) - whole}
    return arrays, meta, events, counters


def _records(data: bytes):
    reader = StreamReader(io.BytesIO(data), skip_magic=False, validate_crcs=True, record_size_limit=None)
    it = reader.records
    while True:
        try:
            record = next(it)
        except StopIteration:
            return
        except EndOfFile:
            # A file cut at a flush ends without a footer: the stream stops on a record boundary.
            return
        if isinstance(record, Footer):
            return
        yield record
