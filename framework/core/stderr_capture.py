"""What native code writes to file descriptor 2, collected instead of shown: a C++ library
that logs there (Pinocchio's URDF parser, Ray's core) then gives one line of our own, not
its multi-line dump."""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile


@contextlib.contextmanager
def stderr_captured():
    """``with stderr_captured() as said:`` ... ``said()`` is the lines written meanwhile
    (known once the block has ended)."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), 2)
        lines: list[str] = []
        try:
            yield lambda: lines
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            lines.extend(line.strip() for line in tmp.read().decode(errors="replace").splitlines())
