"""A sweep from start to end: its folder, the samples still to do, an executor, the table."""

from __future__ import annotations

from typing import Callable

from .executors import open_executor
from .results import Results
from .spec import SweepSpec


def run_sweep(spec: SweepSpec, out, executor: str = "local", workers: int | None = None,
              address: str | None = None, resume: bool = False,
              progress: Callable[[int, int, int], None] | None = None) -> Results:
    """Run every sample of ``spec`` not yet in ``out`` (``resume``: a folder of this sweep).
    ``progress(done, total, failed)`` after each sample. The folder is checked, then the
    executor connected, before anything is written; each sample's rows are on disk as it
    finishes, and results.parquet is whole at the end and at an interruption."""
    results = Results(out, spec, resume)
    done = results.done
    todo = [i for i in range(spec.size) if i not in done]
    failed = sum(1 for r in results.rows if r["status"] != "completed")
    finished = len(done)
    with open_executor(executor, workers, address) as pool:
        results.start(spec.scenario_of().config)
        if progress is not None:
            progress(finished, spec.size, failed)
        try:
            for rows in pool.map(spec, todo):
                results.add(rows)
                finished += 1
                failed += sum(1 for r in rows if r["status"] != "completed")
                if progress is not None:
                    progress(finished, spec.size, failed)
        finally:
            results.consolidate(final=True)
    return results
