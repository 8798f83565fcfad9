"""A sweep's machinery timed against the runs it makes, side by side in one run:

- the same samples run one after the other in this process (``run_scenario``: the floor);
- a sweep of them on one local worker: what the machinery adds per sample (process, seeds,
  scenario overrides, rows, journal, table), as a fraction of one run;
- on the local pool and on a Dask LocalCluster (already started, as a user's cluster would
  be, its start timed apart), with every worker: the parallel efficiency, the floor's time
  over ``workers`` x the sweep's. Beside a cluster the floor is taken in a fork of this
  process made before the cluster started: a LocalCluster's scheduler is a thread of the
  process that starts it, and its event loop slows what else that process runs;
- the machine's own parallel efficiency beside it: the same runs split over ``workers``
  forked processes with no sweep machinery at all (a 2-core virtual machine does not run
  two processes at twice the speed of one).
"""

from __future__ import annotations

import multiprocessing
import shutil
import tempfile
import time
from pathlib import Path

from biped_adrc.core.extras import optional_module
from biped_adrc.run.runner import run_scenario
from biped_adrc.sweep import spec as sweep_spec
from biped_adrc.sweep.executors import dask_local_cluster, default_workers

SAMPLES = 16


def bench_spec(runs: list[str], samples: int = SAMPLES) -> sweep_spec.SweepSpec:
    """``samples`` samples of the built-in paper scenario (each its own seed), ``runs`` each."""
    return sweep_spec.parse({"runs": runs, "samples": samples}, "bench sweep")


def _sequential(spec, indices) -> float:
    start = time.perf_counter()
    for i in indices:
        scenario = spec.scenario_of(spec.sample(i))
        for observer, controller in spec.runs:
            run_scenario(scenario, observer, controller)
    return time.perf_counter() - start


def _split(args) -> float:
    spec, indices = args
    return _sequential(spec, indices)


def _fork_context():
    return multiprocessing.get_context("fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn")


def machine_floor(spec, workers: int) -> float:
    """Wall time of the samples split over ``workers`` forked processes, no sweep machinery."""
    chunks = [list(range(spec.size))[w::workers] for w in range(workers)]
    with _fork_context().Pool(workers) as pool:
        start = time.perf_counter()
        pool.map(_split, [(spec, c) for c in chunks])
        return time.perf_counter() - start


def _sweep(spec, executor: str, workers: int, address: str | None = None) -> tuple[float, float]:
    """(wall time of the sweep, the sum of its runs' own wall times)."""
    folder = Path(tempfile.mkdtemp(prefix="biped-adrc-bench-"))
    try:
        start = time.perf_counter()
        drive = optional_module("biped_adrc.sweep.drive", "bench --sweep")       # results.parquet: [sweep]
        rows = drive.run_sweep(spec, folder / "study", executor, workers, address).rows
        return time.perf_counter() - start, sum(r["wall_s"] for r in rows)
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def _median(values: list[float]) -> float:
    return sorted(values)[len(values) // 2]


def measure_local(runs: list[str], repeat: int = 3, workers: int | None = None, progress=None) -> dict:
    """Medians over ``repeat`` of the sequential time, the one-worker sweep's overhead a sample,
    and the local pool's and the machine's parallel efficiency (each ratio taken within one
    repeat, its times measured back to back). Run it before any Dask cluster of this process:
    Dask's threads outlive its clusters, and the pool forks only a single-threaded process."""
    workers = workers or default_workers()
    spec = bench_spec(runs)
    n = spec.size
    _sequential(spec, [0])                                     # warm: the URDF parsed, the step built
    fig: dict[str, list[float]] = {}
    for r in range(repeat):
        seq = _sequential(spec, range(n))
        wall, runs_wall = _sweep(spec, "local", 1)
        par, _ = _sweep(spec, "local", workers)
        floor = machine_floor(spec, workers)
        for key, value in (("sequential_s", seq), ("local_1_s", wall), ("per_sample_overhead_s", (wall - runs_wall) / n),
                           ("local_n_s", par), ("machine_n_s", floor), ("local_parallel_efficiency", seq / (workers * par)),
                           ("machine_parallel_efficiency", seq / (workers * floor))):
            fig.setdefault(key, []).append(value)
        if progress is not None:
            progress((r + 1) / repeat)
    out = {"samples": n, "runs_per_sample": len(spec.runs), "workers": workers,
           **{k: _median(v) for k, v in fig.items()}}
    out["one_run_s"] = out["sequential_s"] / (n * len(spec.runs))
    out["per_sample_overhead_ratio"] = out["per_sample_overhead_s"] / out["one_run_s"]    # all a sample costs outside its runs
    return out


class DaskBench:
    """A Dask LocalCluster of ``workers`` for the bench, and beside it a fork of this process
    made before the cluster started, where the sequential floor is timed (the module's
    docstring); a context manager: the cluster's start is timed on enter."""

    def __init__(self, workers: int | None = None):
        self.workers = workers or default_workers()

    def __enter__(self) -> "DaskBench":
        self._floor = _fork_context().Pool(1)
        start = time.perf_counter()
        try:
            self.cluster = dask_local_cluster(self.workers)
        except BaseException:
            self._floor.terminate()
            raise
        self.start_s = time.perf_counter() - start
        return self

    def __exit__(self, *exc) -> None:
        self.cluster.close()
        self._floor.terminate()

    def measure(self, runs: list[str], repeat: int = 3, progress=None) -> dict:
        """The cluster's parallel efficiency on ``runs``: each repeat the sequential floor, then
        a sweep on the cluster, back to back; medians."""
        spec = bench_spec(runs)
        self._floor.apply(_split, ((spec, [0]),))              # warm, as measure_local's floor is
        walls, effs = [], []
        for r in range(repeat):
            seq = self._floor.apply(_split, ((spec, list(range(spec.size))),))
            par, _ = _sweep(spec, "dask", self.workers, self.cluster.scheduler_address)
            walls.append(par)
            effs.append(seq / (self.workers * par))
            if progress is not None:
                progress((r + 1) / repeat)
        return {"dask_cluster_start_s": self.start_s, "dask_n_s": _median(walls), "dask_parallel_efficiency": _median(effs)}
