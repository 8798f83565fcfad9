"""What a sweep's table says, per run and per axis value: for each metric the median, the
quartiles and the 95th percentile over the samples that completed, and the fractions of
samples that completed and that fell (``fell``, a run's flag, is 0 on every completed run:
it is told as a fraction of the samples instead)."""

from __future__ import annotations

import math

import numpy as np

from ..analysis.metrics import METRIC_KEYS
from .run import CERTIFIED_PREFIX

FRACTIONS = ("completed", "fell")                     # statuses told as fractions of the samples
SPREAD = tuple(m for m in METRIC_KEYS if m not in FRACTIONS)   # the metrics told by their spread


def fraction(rows: list[dict], status: str) -> float | None:
    """The share of ``rows`` that ended with ``status``; None of no rows."""
    return sum(r["status"] == status for r in rows) / len(rows) if rows else None


def stats(values) -> dict:
    finite = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if not len(finite):
        return {"median": None, "q1": None, "q3": None, "p95": None, "n": 0}
    q1, median, q3, p95 = np.percentile(finite, [25, 50, 75, 95])
    return {"median": float(median), "q1": float(q1), "q3": float(q3), "p95": float(p95), "n": int(len(finite))}


def group(rows: list[dict]) -> dict:
    """{'samples': n, 'completed': fraction, 'fell': fraction, metric: stats} of some rows;
    with a sweep's certificates, also each certified bound's stats and ``holds_<method>``: the
    fraction of the certified samples whose measured tracking bound is within it."""
    done = [r for r in rows if r["status"] == "completed"]
    out = {"samples": len(rows), **{f: fraction(rows, f) for f in FRACTIONS},
           **{m: stats(r[m] for r in done) for m in SPREAD}}
    for column in sorted(k for k in (rows[0] if rows else {}) if k.startswith(CERTIFIED_PREFIX)):
        checked = [r for r in done if r[column] is not None]
        out[column] = stats(r[column] for r in checked)
        out["holds_" + column[len(CERTIFIED_PREFIX):]] = (
            sum(r["tracking_bound"] <= r[column] for r in checked) / len(checked) if checked else None)
    return out


def summarize(rows: list[dict], axes: list[str]) -> dict:
    """{'runs': {run: group}, 'axes': {axis: {value: {run: group}}}}."""
    runs = sorted({r["run"] for r in rows}, key=[r["run"] for r in rows].index)
    out = {"runs": {run: group([r for r in rows if r["run"] == run]) for run in runs}, "axes": {}}
    for axis in axes:
        values = axis_values(rows, axis)
        out["axes"][axis] = {str(v): {run: group([r for r in rows if r["run"] == run and r.get(axis) == v])
                                      for run in runs} for v in values}
    return out


def axis_values(rows: list[dict], axis: str) -> list:
    """The values an axis took: numbers in their order; otherwise (tables, lists, strings) in
    the order of the samples, which is the file's (as the study's report draws them)."""
    seen = list(dict.fromkeys(r.get(axis) for r in sorted(rows, key=lambda r: r.get("sample", 0))))
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in seen)
    return sorted(seen, key=value_order) if numeric else seen


def value_order(value):
    """Numbers in their order, before strings in theirs."""
    return (0, value, "") if isinstance(value, (int, float)) and not isinstance(value, bool) else (1, 0, str(value))
