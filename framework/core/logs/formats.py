"""Which log format a path is written in (by its extension) and read in (by its first bytes)."""

from __future__ import annotations

import codecs
from contextlib import contextmanager
from pathlib import Path

from biped_adrc.core.errors import ConfigError

FORMAT = "biped-adrc run log 1"      # the "format" an MCAP and an NPZ log both record
MCAP_MAGIC = b"\x89MCAP0\r\n"
ZIP_MAGICS = (b"PK\x03\x04", b"PK\x05\x06")     # a zip with members / an empty zip
EXTENSIONS = {".mcap": "mcap", ".npz": "npz"}

# What a file that is not a log most likely is, for the error message.
_FOREIGN = ((b"\x89PNG", "a PNG image"), (b"%PDF", "a PDF document"), (b"\x1f\x8b", "a gzip file"),
            (b"\x93NUMPY", "a single .npy array"), (b"\xff\xd8\xff", "a JPEG image"), (b"GIF8", "a GIF image"),
            (b"\x7fELF", "an executable"), (b"SQLite format 3", "an SQLite database"))
EXPECTED = "expected a run log written by --log (MCAP or NPZ)"


def format_for_writing(path) -> str:
    """'mcap' or 'npz' from the extension of ``path``; a one-line error for any other."""
    suffix = Path(path).suffix.lower()
    if suffix not in EXTENSIONS:
        allowed = ", ".join(EXTENSIONS)
        shown = f"'{suffix}'" if suffix else "no extension"
        raise ConfigError(f"log file has {shown}; allowed: {allowed}", str(path))
    return EXTENSIONS[suffix]


@contextmanager
def writing(path):
    """Around a writer's file operations: an OSError becomes a one-line ConfigError naming ``path``."""
    try:
        yield
    except OSError as exc:
        raise ConfigError(f"cannot write the log ({exc.strerror})", str(path)) from None


def format_of_content(path) -> str:
    """'mcap' or 'npz' from the first bytes of the file, whatever its name says."""
    p = Path(path)
    try:
        with open(p, "rb") as f:
            head = f.read(16)
    except FileNotFoundError:
        raise ConfigError("log file not found", str(path)) from None
    except IsADirectoryError:
        raise ConfigError(f"is a directory; {EXPECTED}", str(path)) from None
    except OSError as exc:
        raise ConfigError(f"cannot read the log ({exc.strerror})", str(path)) from None
    if head.startswith(MCAP_MAGIC):
        return "mcap"
    if head.startswith(ZIP_MAGICS):
        return "npz"
    if not head:
        raise ConfigError(f"empty file; {EXPECTED}", str(path))
    if MCAP_MAGIC.startswith(head):
        raise ConfigError("truncated MCAP log: the file ends inside its magic bytes", str(path))
    raise ConfigError(f"not a run log: this is {describe(p, head)}; {EXPECTED}", str(path))


def describe(path: Path, head: bytes) -> str:
    for magic, what in _FOREIGN:
        if head.startswith(magic):
            return what
    try:
        with open(path, "rb") as f:
            codecs.getincrementaldecoder("utf-8")().decode(f.read(4096), final=False)
    except UnicodeDecodeError:
        return f"a binary file starting with {head[:8]!r}"
    return "a text file"
