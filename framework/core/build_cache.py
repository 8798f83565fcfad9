"""Where the things built on first use are kept: the firmware and its simavr harness, the native
contact step. ``$XDG_CACHE_HOME/biped-adrc/<kind>/<name>-<digest>/`` (``~/.cache/...``), one
folder per version of what went into the build, so two checkouts never share a stale one.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path


def cache_root() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "biped-adrc"


def build_dir(kind: str, name: str, inputs: Iterable[bytes]) -> Path:
    """The folder of one build of ``name``, keyed by the bytes of everything it is built from."""
    digest = hashlib.sha1()
    for chunk in inputs:
        digest.update(chunk)
    return cache_root() / kind / f"{name}-{digest.hexdigest()[:12]}"


@contextmanager
def build_lock(out: Path) -> Iterator[None]:
    """Held while building into ``out``: two processes building at once take turns."""
    out.mkdir(parents=True, exist_ok=True)
    with open(out / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        yield
