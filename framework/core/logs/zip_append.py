"""A zip archive (stored members, no compression) that is a complete, valid zip after every
``commit``: the old central directory is cut off, then the members added since the last
commit and a fresh directory listing every member are written in one write call.

A process killed during a commit leaves the members of earlier commits whole, in order,
followed by at most a cut prefix of the new bytes: ``scan`` reads the whole members from
their local headers, which is how a log of a run that died is read. (Python's ``zipfile``
in mode "a" overwrites the old directory in place, which can leave old bytes behind new.)
"""

from __future__ import annotations

import struct
import zlib

_LOCAL = struct.Struct("<IHHHHHIIIHH")          # local file header
_CENTRAL = struct.Struct("<IHHHHHHIIIHHHHHII")  # central directory entry
_END = struct.Struct("<IHHHHIIH")               # end of central directory
_DOS_DATE = (1 << 5) | 1                        # 1980-01-01: members carry no time
MAX_MEMBERS = 0xFFFF                            # without zip64 records
MAX_OFFSET = 0xFFFFFFFF


class AppendOnlyZip:
    """Write members to the open binary file ``f`` (positioned at 0, empty)."""

    def __init__(self, f):
        self._f = f
        self._entries: list[bytes] = []          # central directory entries, packed
        self._directory_at = 0          # where the current central directory starts
        self._pending: list[bytes] = []
        self._pending_size = 0

    @property
    def members(self) -> int:
        return len(self._entries)

    def add(self, name: str, data: bytes) -> None:
        raw = name.encode()
        crc = zlib.crc32(data)
        offset = self._directory_at + self._pending_size
        if len(self._entries) >= MAX_MEMBERS or offset + len(data) > MAX_OFFSET:
            raise OverflowError("zip without zip64 records is full")
        header = _LOCAL.pack(0x04034B50, 20, 0, 0, 0, _DOS_DATE, crc, len(data), len(data), len(raw), 0) + raw
        self._entries.append(_CENTRAL.pack(0x02014B50, 20, 20, 0, 0, 0, _DOS_DATE, crc, len(data), len(data), len(raw),
                                           0, 0, 0, 0, 0o644 << 16, offset) + raw)
        self._pending += [header, data]
        self._pending_size += len(header) + len(data)

    def commit(self) -> None:
        """Write what was added and a central directory listing every member, then flush."""
        start = self._directory_at + self._pending_size
        directory = b"".join(self._entries)
        end = _END.pack(0x06054B50, 0, 0, len(self._entries), len(self._entries), len(directory), start, 0)
        blob = b"".join(self._pending) + directory + end
        self._f.truncate(self._directory_at)
        self._f.seek(self._directory_at)
        view = memoryview(blob)
        while view:
            view = view[self._f.write(view):]
        self._f.flush()
        self._directory_at = start
        self._pending, self._pending_size = [], 0


def scan(data: bytes) -> tuple[list[tuple[str, bytes]], int, bool]:
    """The whole stored members at the start of ``data``, from their local headers:
    (members as (name, bytes), where the whole members end, whether a complete central
    directory and end record follow and close the file). A member whose CRC does not match
    raises ValueError (damage, which a kill cannot cause)."""
    members, pos, size = [], 0, len(data)
    while pos + _LOCAL.size <= size and data[pos:pos + 4] == b"PK\x03\x04":
        _, _, _, method, _, _, crc, csize, _, nlen, xlen = _LOCAL.unpack_from(data, pos)
        start = pos + _LOCAL.size + nlen + xlen
        if start + csize > size:
            break
        name = data[pos + _LOCAL.size:pos + _LOCAL.size + nlen].decode()
        body = data[start:start + csize]
        if method != 0 or zlib.crc32(body) != crc:
            raise ValueError(f"member {name!r} at byte {pos} is damaged")
        members.append((name, body))
        pos = start + csize
    closed = data[pos:pos + 4] == b"PK\x01\x02" and data[-_END.size:-_END.size + 4] == b"PK\x05\x06"
    return members, pos, closed
