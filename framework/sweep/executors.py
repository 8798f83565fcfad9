"""Where a sweep's samples run. An executor is opened (``with open_executor(...) as ex``:
connected, workers started) before anything is written, then ``ex.map(spec, indices)``
yields each sample's rows as it finishes, in whatever order:

- ``local``: a process pool over this machine's cores (concurrent.futures): the default,
  nothing to set up. Its workers are forks of this process where that is safe (Linux, one
  Python thread): they start in milliseconds with the modules and the robot already loaded;
  elsewhere fresh interpreters;
- ``dask``: dask.distributed -- ``address`` joins a running scheduler (tcp://host:8786), so
  the same command runs on a Dask cluster on Kubernetes or a batch system; without one, a
  LocalCluster of ``workers`` single-threaded processes;
- ``ray``: ``ray.init(address)``, or a local Ray with ``workers`` CPUs.

Dask and Ray are optional extras (``pip install 'biped-adrc[dask]'``, ``[ray]``). A worker
builds each sample from the sweep and the index alone (no pickled models), and a worker
process reuses what it parsed once (robot.py's URDF cache).
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import socket
import threading
from collections.abc import Iterator

from ..core.errors import UserError
from ..core.extras import require
from ..core.stderr_capture import stderr_captured
from ..run.scenario import Scenario, build
from .run import run_samples
from .spec import SweepSpec

CONNECT_TIMEOUT_S = 10.0


def default_workers() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)


class Executor:
    """Runs samples somewhere; a context manager (connect on enter, release on exit)."""

    def __init__(self, workers: int | None = None, address: str | None = None):
        self.workers = workers or default_workers()
        self.address = address

    def __enter__(self) -> "Executor":
        return self

    def __exit__(self, *exc) -> None:
        pass

    def map(self, spec: SweepSpec, indices: list[int]) -> Iterator[list[dict]]:
        raise NotImplementedError


class LocalExecutor(Executor):
    def __init__(self, workers=None, address=None):
        if address:
            raise UserError("--address is for the dask and ray executors; the local one uses this machine")
        super().__init__(workers)

    def __enter__(self):
        self._pools = []
        return self

    def __exit__(self, *exc):
        for pool in self._pools:
            pool.shutdown(wait=True, cancel_futures=True)

    def map(self, spec, indices):
        if not indices:
            return
        pool = cf.ProcessPoolExecutor(max_workers=min(self.workers, len(indices)), mp_context=_start_method())
        self._pools.append(pool)
        futures = [pool.submit(run_samples, spec, batch) for batch in batches(indices, self.workers)]
        try:
            for future in cf.as_completed(futures):
                yield from future.result()
        finally:
            # Not pool.shutdown(wait=False): it forgets the pool's manager thread, a later
            # shutdown(wait=True) then does not wait for it, and while it lives the next pool
            # of this process cannot fork (_start_method). Leaving the executor ends the workers.
            for future in futures:
                future.cancel()


def _start_method():
    """fork where it is safe: a fork of a process with other Python threads may deadlock."""
    if "fork" in multiprocessing.get_all_start_methods() and threading.active_count() == 1:
        return multiprocessing.get_context("fork")
    return multiprocessing.get_context("spawn")


# What a Dask worker loads when it starts (``dask worker --preload biped_adrc.sweep.executors``
# on a cluster): this module, then dask_setup below.
DASK_PRELOAD = "biped_adrc.sweep.executors"


def dask_setup(worker=None) -> None:
    """A Dask preload's hook: import everything and build the built-in scenario once (its
    URDF parsed, the compiled physics step loaded), so that no sample pays for a cold start."""
    build(Scenario.load(None))


# A Dask server's periodic callbacks share the GIL with what its process computes: the
# statistical profiler walks the worker thread's stack every 10 ms, the GIL monitor samples
# every 1 ms, the event-loop tick runs every 20 ms, the system and memory monitors every 0.5
# and 0.1 s. Measured on the paper scenario: with them, a sample in a worker took ~10 % longer
# than in a bare process, and this process's own work ~18 % longer beside an idle cluster
# (its scheduler is a thread here); with the profiler and the GIL monitor off and the rest at
# 1 s, 1-3 %. A sweep's samples are short CPU-bound runs that nobody profiles.
QUIET_CLUSTER = {"distributed.worker.profile.enabled": False,
                 "distributed.admin.system-monitor.gil.enabled": False,
                 "distributed.admin.tick.interval": "1s",
                 "distributed.admin.system-monitor.interval": "1s",
                 "distributed.worker.memory.monitor-interval": "1s"}


def dask_local_cluster(workers: int):
    """A LocalCluster of ``workers`` single-threaded processes, preloaded, no dashboard, its
    monitors quiet (QUIET_CLUSTER)."""
    distributed, dask = require("dask.distributed", "--executor dask"), require("dask", "--executor dask")
    with dask.config.set(QUIET_CLUSTER):
        return distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                        dashboard_address=None, preload=[DASK_PRELOAD])


class DaskExecutor(Executor):
    def __enter__(self):
        distributed = require("dask.distributed", "--executor dask")
        self.cluster = None
        try:
            if self.address:
                self.client = distributed.Client(self.address, timeout=CONNECT_TIMEOUT_S)
            else:
                self.cluster = dask_local_cluster(self.workers)
                self.client = distributed.Client(self.cluster)
        except (OSError, TimeoutError) as exc:
            raise UserError(f"--address {self.address}: no Dask scheduler answered within "
                            f"{CONNECT_TIMEOUT_S:g} s ({str(exc).splitlines()[0]})") from None
        self._as_completed = distributed.as_completed
        return self

    def __exit__(self, *exc):
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def map(self, spec, indices):
        if not indices:
            return
        groups = batches(indices, len(self.client.scheduler_info()["workers"]) or self.workers)
        # The sweep goes with each task: it is a few hundred bytes, a scatter a round trip to every worker.
        futures = self.client.map(run_samples, [spec] * len(groups), groups, pure=False)
        try:
            for future in self._as_completed(futures):
                yield from future.result()
        finally:
            self.client.cancel(futures)


# Dask's own advice is tasks of 100 ms or more: below that its scheduler (on the same cores,
# for a LocalCluster) and a pool's pickling of the sweep for every task cost a visible share.
# Samples go out in batches, about four a worker, at most MAX_BATCH samples each, so that a
# short sample is no longer a task of its own.
MAX_BATCH = 8


def batches(indices: list[int], workers: int) -> list[list[int]]:
    """``indices`` in consecutive batches of about len / (4 workers), 1 to MAX_BATCH each."""
    size = max(1, min(MAX_BATCH, len(indices) // (4 * max(workers, 1))))
    return [indices[i:i + size] for i in range(0, len(indices), size)]


class RayExecutor(Executor):
    def __enter__(self):
        ray = self.ray = require("ray", "--executor ray")
        quiet = dict(include_dashboard=False, log_to_driver=False, logging_level="ERROR", configure_logging=True)
        if self.address and self.address != "auto":
            reachable(self.address, "Ray")       # ray.init itself retries an unreachable head for ever
        try:
            with stderr_captured():              # Ray's core logs each retry of a connection there
                if self.address:
                    ray.init(address=self.address, **quiet)
                else:
                    ray.init(num_cpus=self.workers, **quiet)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            raise UserError(f"--address {self.address}: cannot join the Ray cluster ({str(exc).splitlines()[0]})") \
                from None
        return self

    def __exit__(self, *exc):
        self.ray.shutdown()

    def map(self, spec, indices):
        ray = self.ray
        task = ray.remote(num_cpus=1)(run_samples)
        shared = ray.put(spec)
        pending = [task.remote(shared, batch) for batch in batches(indices, int(ray.cluster_resources().get("CPU", self.workers)))]
        try:
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                yield from ray.get(done[0])
        finally:
            for ref in pending:
                ray.cancel(ref)


def reachable(address: str, what: str) -> None:
    """A UserError unless something accepts a TCP connection at ``address`` ([scheme://]host:port)."""
    host, _, port = address.split("://")[-1].rpartition(":")
    if not host or not port.isdigit():
        raise UserError(f"--address {address}: needs host:port, e.g. 10.0.0.5:6379")
    try:
        socket.create_connection((host, int(port)), timeout=CONNECT_TIMEOUT_S).close()
    except OSError as exc:
        reason = f"no answer within {CONNECT_TIMEOUT_S:g} s" if isinstance(exc, TimeoutError) else exc.strerror or exc
        raise UserError(f"--address {address}: no {what} cluster there ({reason})") from None


EXECUTORS = {"local": LocalExecutor, "dask": DaskExecutor, "ray": RayExecutor}


def open_executor(name: str, workers: int | None = None, address: str | None = None) -> Executor:
    if name not in EXECUTORS:
        raise UserError(f"--executor {name!r}: allowed: {', '.join(EXECUTORS)}")
    return EXECUTORS[name](workers, address)
