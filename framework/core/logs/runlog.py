"""The record of one run, filled tick by tick (preallocated; ``trimmed`` drops the unused tail).

Keys: t (N,), y, q_true, v_true, q_hat, v_hat, rho_hat, q_ref, v_ref, a_ref (N, n),
u_cmd, u (N, m: asked for and applied after saturation), tip_forces and tip_positions (N, k, 3:
the simulated truth of the tips, in meta "tips" order),
flags (N,) with bit 1 = NaN measurement held. ``meta`` carries coordinate names,
actuated indices, plugin names, gains, version and the scenario (logs/meta.py).

A log can stream to a file as it fills (``stream_to``; files.py): ``flush`` hands the
writer the rows, events and a transport-counters sample since the last flush, ``close``
flushes and finishes the file. The loop flushes every logs.FLUSH_TICKS ticks, so a tick
costs nothing more than ``append``.
"""

from __future__ import annotations

import numpy as np

from .files import open_writer, read_log

FLAG_NAN_MEASUREMENT = 1
ENDINGS = ("safe_stop", "diverged", "fell", "aborted", "incomplete")   # event kinds that end a run


class RunLog:
    def __init__(self, capacity: int, n: int, m: int, k: int, meta: dict):
        self.meta = meta
        self.size = 0
        z = lambda *shape: np.full(shape, np.nan)
        self.arrays = {
            "t": z(capacity), "y": z(capacity, n), "q_true": z(capacity, n), "v_true": z(capacity, n),
            "q_hat": z(capacity, n), "v_hat": z(capacity, n), "rho_hat": z(capacity, n),
            "q_ref": z(capacity, n), "v_ref": z(capacity, n), "a_ref": z(capacity, n),
            "u_cmd": z(capacity, m), "u": z(capacity, m), "tip_forces": z(capacity, k, 3),
            "tip_positions": z(capacity, k, 3),
            "flags": np.zeros(capacity, dtype=np.int64),
        }
        self.events: list[dict] = []
        self._bind()

    def _bind(self) -> None:
        a = self.arrays
        self._columns = tuple(a[key] for key in (
            "t", "y", "q_hat", "v_hat", "rho_hat", "q_ref", "v_ref", "a_ref", "u_cmd", "u",
            "q_true", "v_true", "tip_forces", "tip_positions", "flags"))
        self._tip_shape = a["tip_forces"].shape[1:]
        self.counters: list[dict] = []      # transport counters, sampled at each flush
        self.sink = None

    @classmethod
    def from_arrays(cls, arrays: dict, meta: dict, events: list, counters: list = ()) -> "RunLog":
        """A full log from stored arrays (open_log); a column the log's version did not record
        (tip_positions before 0.2) reads as NaN."""
        log = cls.__new__(cls)
        log.meta, log.events, log.arrays = meta, list(events), dict(arrays)
        log.size = len(arrays["t"])
        if "tip_positions" not in log.arrays:
            log.arrays["tip_positions"] = np.full(log.arrays["tip_forces"].shape, np.nan)
        log._bind()
        log.counters = list(counters)
        return log

    @property
    def columns(self) -> dict:
        """Every array's dtype and per-row shape: what a log file needs to restore it."""
        return {k: {"dtype": v.dtype.str, "shape": list(v.shape[1:])} for k, v in self.arrays.items()}

    def append(self, t, y, est, ref, u_cmd, u, meas, flags: int = 0) -> None:
        i = self.size
        (t_, y_, q_hat, v_hat, rho_hat, q_ref, v_ref, a_ref, u_cmd_, u_, q_true, v_true, forces, positions,
         flags_) = self._columns
        t_[i] = t
        y_[i] = y
        q_hat[i] = est.q
        v_hat[i] = est.v
        if est.rho is not None:
            rho_hat[i] = est.rho
        q_ref[i] = ref.q
        v_ref[i] = ref.v
        a_ref[i] = ref.a
        u_cmd_[i] = u_cmd
        u_[i] = u
        if meas.true_q is not None:
            q_true[i] = meas.true_q
            v_true[i] = meas.true_v
        tip = meas.tip_forces
        if tip is not None and tip.shape == self._tip_shape:
            forces[i] = tip
        tip = meas.tip_positions
        if tip is not None and tip.shape == self._tip_shape:
            positions[i] = tip
        flags_[i] = flags
        self.size = i + 1

    def event(self, t: float, kind: str, detail: str = "") -> None:
        self.events.append({"t": float(t), "kind": kind, "detail": detail})

    def __getitem__(self, key: str) -> np.ndarray:
        return self.arrays[key][: self.size]

    # --- streaming to a file -----------------------------------------------------------
    def stream_to(self, writer, counters=None) -> None:
        """Send everything from now on to ``writer`` (biped_adrc.core.logs.open_writer); ``counters``:
        a callable returning the transport's counters as a dict, sampled at each flush."""
        self.sink, self._sample_counters = writer, counters
        self._rows_sent = self._events_sent = 0

    def flush(self) -> None:
        i, j = self._rows_sent, self.size
        sample = None
        if self._sample_counters is not None:
            sample = {"t": float(self.arrays["t"][j - 1]) if j else 0.0, **self._sample_counters()}
            self.counters.append(sample)
        events = self.events[self._events_sent:]
        self._rows_sent, self._events_sent = j, len(self.events)
        self.sink.write({k: v[i:j] for k, v in self.arrays.items()}, events, sample)

    def close(self) -> None:
        """Flush and finish the file (no-op without one). If writing fails the file keeps its
        last flush and the error propagates."""
        sink = self.sink
        if sink is None:
            return
        try:
            self.flush()
        except BaseException:
            sink.abandon()
            raise
        finally:
            self.sink = None
        sink.close(self.status())

    def status(self) -> str:
        """'completed', or the kind of the event that ended the run: 'safe_stop', 'diverged',
        'aborted' (an exception), 'incomplete' (read back from a log its process never closed)."""
        for ev in reversed(self.events):
            if ev["kind"] in ENDINGS:
                return ev["kind"]
        return "completed"

    def save(self, path) -> None:
        """Write the whole log to ``path`` (.mcap or .npz) at once."""
        self.stream_to(open_writer(path, self.meta, self.columns))
        self.close()


def open_log(path) -> RunLog:
    """The RunLog stored in ``path`` (MCAP or NPZ, finished or cut at a flush)."""
    return RunLog.from_arrays(*read_log(path))
