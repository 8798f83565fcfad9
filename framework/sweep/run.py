"""One sample of a sweep, in a worker: its scenario built from the sweep and the sample's
index alone, every run of the sweep on it, one row a run.

A row: ``sample``, ``seed``, one column per axis key (as written in the sweep file), ``run``,
``status`` (completed, diverged, fell, safe_stop, or error), ``error`` (the one-line message, empty
when none), the metric keys of ``compare --json`` and ``wall_s``. A sample that cannot be
built or run is rows with status ``error``, never the end of the sweep.
"""

from __future__ import annotations

import json
import time
import traceback

from ..analysis import certificate_check
from ..analysis.metrics import METRIC_KEYS
from ..core.errors import UserError
from ..run.runner import run_label, run_scenario
from ..run.tuning import make_tuner
from .spec import SweepSpec


def cell(value):
    """An axis value as a table cell: numbers, strings and booleans as they are, anything
    else (a list, a table) as its JSON text."""
    if isinstance(value, (bool, int, float, str)) or value is None:
        return value
    return json.dumps(value)


def run_sample(spec: SweepSpec, index: int) -> list[dict]:
    """The rows of sample ``index``: one per run of the sweep."""
    sample = spec.sample(index)
    head = {"sample": index, "seed": sample.seed, **{key: cell(v) for key, v in sample.values.items()}}
    rows = []
    try:
        scenario = spec.scenario_of(sample)
    except UserError as exc:
        return [_failed(head, observer, controller, str(exc), 0.0) for observer, controller in spec.runs]
    for observer, controller in spec.runs:
        start = time.perf_counter()
        try:
            run = run_scenario(scenario, observer, controller)
        except UserError as exc:
            rows.append(_failed(head, observer, controller, str(exc), time.perf_counter() - start))
            continue
        except Exception as exc:           # a bug in a plugin, say: the sweep goes on, the row says what
            where = traceback.extract_tb(exc.__traceback__)[-1]
            message = f"{type(exc).__name__}: {exc} ({where.filename.rsplit('/', 1)[-1]}:{where.lineno})"
            rows.append(_failed(head, observer, controller, message, time.perf_counter() - start))
            continue
        m = run.metrics
        ending = [e["detail"] for e in run.log.events if e["kind"] == m["status"]]
        rows.append({**head, "run": run_label(observer, controller), "status": m["status"],
                     "error": ending[-1] if ending and m["status"] != "completed" else "",
                     **{key: _number(m[key]) for key in METRIC_KEYS}, "wall_s": time.perf_counter() - start,
                     **_certified(spec, scenario, run)})
    return rows


def run_samples(spec: SweepSpec, indices: list[int]) -> list[list[dict]]:
    """The rows of several samples, one list a sample (a batch sent to a worker as one task)."""
    return [run_sample(spec, i) for i in indices]


CERTIFIED_PREFIX = "certified_bound_"


def certified_column(method: str) -> str:
    return CERTIFIED_PREFIX + method


def _certified(spec: SweepSpec, scenario, run) -> dict:
    """The certified tracking bound of each of the sweep's tuners for the disturbance this run
    measured; null where there is none (a run that did not complete, a run without GPI and
    eq. (13) gains)."""
    out = {certified_column(m): None for m in spec.certify}
    if not spec.certify or run.metrics["status"] != "completed":
        return out
    try:
        gains = certificate_check.run_gains(run.exp)
    except UserError:
        return out
    bounds = certificate_check.disturbance_bounds(run.exp, run.log)        # once, for every tuner
    for method in spec.certify:
        tuner, _ = make_tuner(scenario, run.exp, method)
        check = certificate_check.check(run.exp, run.log, tuner, method, run.metrics["tracking_bound"], gains, bounds)
        out[certified_column(method)] = check["certified_tracking_bound"]
    return out


def _number(value) -> float | None:
    """A metric as a float column's cell: a count as its number, a flag (``fell``) as 1.0 or
    0.0, and null for a value that does not exist."""
    return None if value is None else float(value)


def _failed(head: dict, observer: str, controller: str, message: str, wall: float) -> dict:
    return {**head, "run": run_label(observer, controller), "status": "error", "error": message,
            **{key: None for key in METRIC_KEYS}, "wall_s": wall}
