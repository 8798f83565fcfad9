"""JSON for the logs: strict JSON for message payloads, which have no NaN or infinity.

A non-finite number in a message becomes ``null`` (NaN) or the string ``"Infinity"`` /
``"-Infinity"``; ``to_array`` restores them, so a float64 array survives bit for bit (JSON
floats are written by ``repr``, the shortest string that reads back to the same double).
Meta and events are Python's JSON (``allow_nan``): they are finite except for a scenario
value a user wrote as ``inf``/``nan`` in TOML, which then round-trips too.
"""

from __future__ import annotations

import json
import re

import numpy as np

_payload = json.JSONEncoder(separators=(",", ":"), allow_nan=True).encode
_NON_FINITE = re.compile(r"NaN|-?Infinity")


def _strict(match: re.Match) -> str:
    token = match.group()
    return "null" if token == "NaN" else f'"{token}"'


def encode_payloads(columns: dict[str, np.ndarray], rows: int) -> list[bytes]:
    """One JSON object per row: {name: columns[name][row], ...} (scalars or nested lists).

    The keys are fixed identifiers, so the only NaN/Infinity tokens are numbers.
    """
    lists = {name: col.tolist() for name, col in columns.items()}
    finite = all(np.isfinite(col).all() for col in columns.values() if col.dtype.kind == "f")
    names = list(lists)
    out = []
    for r in range(rows):
        text = _payload({name: lists[name][r] for name in names})
        if not finite:
            text = _NON_FINITE.sub(_strict, text)
        out.append(text.encode())
    return out


def to_array(values: list, dtype: str, shape: tuple[int, ...]) -> np.ndarray:
    """The inverse of encode_payloads for one field collected over rows (numpy itself reads
    None as NaN and "Infinity" as inf when it converts to float)."""
    out = np.array(values, dtype=np.dtype(dtype))
    expected = (len(values),) + tuple(shape)
    if out.shape != expected:
        if out.size != int(np.prod(expected)):
            raise ValueError(f"rows of shape {out.shape[1:]}, expected {tuple(shape)}")
        out = out.reshape(expected)
    return out


def dumps(obj) -> str:
    """Meta and events: Python's JSON, keys in order."""
    return json.dumps(obj, allow_nan=True, default=_default)


def _default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer, np.bool_)):
        return o.item()
    if isinstance(o, tuple):
        return list(o)
    return str(o)


def normalized(obj):
    """``obj`` as it reads back from JSON (tuples -> lists, numpy -> Python): a log's meta is
    kept in this form in memory too, so a run and its read-back log compare equal."""
    return json.loads(dumps(obj))
