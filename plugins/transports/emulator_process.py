"""An emulator (a board or actuators, and the simulated robot behind it) in a process of its
own, so that the control loop's process holds its interpreter alone: a thread of the loop's
process that steps a plant would hold the interpreter lock for the length of a physics step,
and the loop would wait for it (late ticks, missed replies).

The child is ``python -m biped_adrc.plugins.transports.emulator_process CONN MEM``, a fresh
interpreter (nothing of the loop's process is copied into it, and the caller's main module
is never re-imported). Over the socket CONN it receives the plant's parts (robot, contact
model, actuated coordinates, state: the rebuilt plant runs bit for bit the same trajectory)
and a factory named ``module:function`` that builds the emulator; then it serves requests:
``call`` a method, ``get`` / ``set`` an attribute (fault injection, counters). The plant's
true state, for the run's metrics only, is published in the shared memory MEM after every
change (a sequence lock), so reading it costs the loop no system call.

The child ends when asked, and when the parent closes the socket or dies (it reads
end-of-file); it ignores Ctrl-C, which the parent handles. ``stop`` kills it if it does not
end in time, so no emulator outlives its transport.
"""

from __future__ import annotations

import gc
import importlib
import mmap
import pickle
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import traceback
from multiprocessing.connection import Connection

import numpy as np

from biped_adrc.api import UserError
from biped_adrc.model.plant import Plant  # beyond the API: the plant is rebuilt in the emulator's process

START_TIMEOUT_S = 60.0          # a cold start imports Pinocchio
STOP_TIMEOUT_S = 5.0
MODULE = "biped_adrc.plugins.transports.emulator_process"


class EmulatorFailed(UserError):
    """The emulator process could not start, or died."""


# --- the true state in shared memory ----------------------------------------------------------

class Truth:
    """(time, q, v) of the plant, written by one process and read by another, and -- for a
    lockstep emulator -- how far it has served the host.

    Layout of the shared doubles: [consumed, written, seq, t, ended, q (n), v (n)]. The writer makes
    seq odd while it writes the state, so a reader that sees the same even seq before and
    after copying has a consistent state. ``t`` is the ``time.perf_counter()`` instant the
    state belongs to (CLOCK_MONOTONIC on Linux: the same clock in every process), or, in
    lockstep, the emulator's virtual time.

    ``consumed`` counts what the emulator has taken from the host and finished with (bytes
    of a serial stream, CAN frames), ``written`` what it has sent back. A lockstep host that
    has sent ``consumed`` and received ``written`` knows no answer is still coming: an
    answer missing then is missing, at once, whatever the machine's speed.

    ``ended`` is set once the plant has ended the run (it fell, it blew up): its emulator
    then goes silent, and the host asks why (EmulatorProcess.ending) instead of waiting for
    answers that will not come."""

    HEAD = 5

    def __init__(self, n: int, fd: int | None = None):
        self.n = n
        size = 8 * (self.HEAD + 2 * n)
        if fd is None:
            self.file = tempfile.TemporaryFile()
            self.file.truncate(size)
            fd = self.file.fileno()
        else:
            self.file = None
        self.fd = fd
        self._map = mmap.mmap(fd, size)
        self._buf = np.frombuffer(self._map, dtype=np.float64)
        self._last_progress = (0.0, 0.0)
        self._last_ended = False

    def close(self) -> None:
        """Unmap; later reads return the last state."""
        if self._buf is None:
            return
        self._last = self.read()
        self._last_progress = self.progress()
        self._last_ended = self.ended
        self._buf = None
        try:
            self._map.close()
        except BufferError:             # a reader still holds a view: the GC closes it
            pass
        if self.file is not None:
            self.file.close()

    def publish(self, t: float, q: np.ndarray, v: np.ndarray) -> None:
        buf, n, h = self._buf, self.n, self.HEAD
        buf[2] += 1.0
        buf[3] = t
        buf[h:h + n] = q
        buf[h + n:] = v
        buf[2] += 1.0

    def served(self, consumed: int = 0, written: int = 0) -> None:
        """Count ``consumed`` more of the host's traffic as finished with and ``written``
        more as sent back (the writer's answers are out before it counts them)."""
        buf = self._buf
        if written:
            buf[1] += written
        if consumed:
            buf[0] += consumed

    def end(self) -> None:
        self._buf[4] = 1.0

    @property
    def ended(self) -> bool:
        return self._last_ended if self._buf is None else bool(self._buf[4])

    def progress(self) -> tuple[float, float]:
        """(consumed, written) so far."""
        buf = self._buf
        if buf is None:
            return self._last_progress
        return float(buf[0]), float(buf[1])

    def read(self) -> tuple[float, np.ndarray, np.ndarray]:
        buf, n, h = self._buf, self.n, self.HEAD
        if buf is None:
            t, q, v = self._last
            return t, q.copy(), v.copy()
        while True:
            seq = buf[2]
            if seq % 2.0 == 0.0:
                t, q, v = float(buf[3]), buf[h:h + n].copy(), buf[h + n:].copy()
                if buf[2] == seq:
                    return t, q, v
            time.sleep(0)

    def at(self, when: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(q, v); with ``when``, q carried forward to that instant with v (the state is at
        most a physics step old, so the error is of order a dt^2 / 2: micro-radians)."""
        t, q, v = self.read()
        if when is not None and when > t:
            q = q + v * (when - t)
        return q, v


# --- the child --------------------------------------------------------------------------------

def plant_parts(plant) -> bytes:
    """What rebuilds ``plant`` in another process: robot, contact model, actuated coordinates,
    pushes, the scenario's fall rules and state (a Plant's own row views into its work space
    do not survive pickling)."""
    return pickle.dumps((plant.robot, plant.contact, plant.actuated, plant.pushes, plant.fall, plant.q, plant.v, plant.t))


def rebuild_plant(parts: bytes):
    robot, contact, actuated, pushes, fall, q, v, t = pickle.loads(parts)
    plant = Plant(robot, contact, actuated, pushes, fall=fall)
    plant.reset(q, v, t)
    return plant


def _resolve(target: str):
    module, _, name = target.partition(":")
    return getattr(importlib.import_module(module), name)


def _child(conn: Connection, mem_fd: int) -> None:
    target, parts, kwargs = pickle.loads(conn.recv_bytes())
    obj = None
    try:
        plant = rebuild_plant(parts)
        truth = Truth(plant.n, mem_fd)
        endings = []                           # what ended the plant's run, for the host to ask

        def ended(outcome):
            endings.append(outcome)
            truth.end()
        plant.on_end = ended
        truth.publish(time.perf_counter(), plant.q, plant.v)
        obj, info = _resolve(target)(plant, truth, **kwargs)
        # An emulator is a real-time loop too: a collection of the older generations stopped
        # it for milliseconds at the same simulated time every run (a late reply each), and
        # it makes no reference cycles (none left to collect after a run).
        gc.disable()
        conn.send(("ready", info))
    except BaseException as exc:            # the reason goes to the parent, which raises it
        message = str(exc) if isinstance(exc, UserError) else f"{type(exc).__name__}: {exc}"
        try:
            conn.send(("failed", message, traceback.format_exc()))
        except OSError:
            pass
        if obj is not None:
            obj.stop()
        return
    try:
        while True:
            try:
                op, name, args = conn.recv()
            except (EOFError, OSError):     # the parent is gone
                break
            if op == "stop":
                break
            try:
                if op == "ending":
                    result = endings[0] if endings else None
                elif op == "call":
                    result = getattr(obj, name)(*args)
                elif op == "get":
                    result = getattr(obj, name)
                else:
                    setattr(obj, name, args[0])
                    result = None
                conn.send(("ok", result))
            except Exception as exc:
                conn.send(("error", f"{type(exc).__name__}: {exc}"))
    finally:
        obj.stop()
        try:
            conn.send(("stopped", _snapshot(obj)))
        except OSError:
            pass


def _snapshot(obj) -> dict:
    """The emulator's public attributes and properties that pickle, for inspection after it
    stopped (what it received and sent, its counters)."""
    names = [k for k in vars(obj) if not k.startswith("_")]
    names += [k for k, v in vars(type(obj)).items() if isinstance(v, property) and not k.startswith("_")]
    out = {}
    for name in names:
        try:
            value = getattr(obj, name)
            pickle.dumps(value)
        except Exception:
            continue
        out[name] = value
    return out


SWITCH_INTERVAL_S = 1e-4


def main(argv: list[str]) -> int:
    signal.signal(signal.SIGINT, signal.SIG_IGN)      # the parent stops us
    # The emulator's threads (bus, physics, board) hand the interpreter to one another: a
    # thread that wants it waits up to the switch interval (5 ms by default) for the holder.
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    _child(Connection(int(argv[0])), int(argv[1]))
    return 0


# --- the parent's handle ----------------------------------------------------------------------

class EmulatorProcess:
    """The parent's end: start the child, talk to it, stop it (idempotent).

    ``target`` is ``"module:function"``; the function is called in the child as
    ``function(plant, truth, **kwargs)`` and returns ``(emulator, info)``: the emulator has a
    ``stop()`` and ``info`` (picklable) is handed back as :attr:`info`."""

    def __init__(self, target: str, plant, kwargs: dict | None = None, name: str = "emulator",
                 fds: tuple[int, ...] = ()):
        """``fds``: descriptors the child inherits under the same numbers (e.g. the emulator's
        ends of socket pairs named in ``kwargs``); the caller closes its copies afterwards."""
        self.name = name
        self.plant_state = Truth(plant.n)
        ours, theirs = socket.socketpair()
        self._lock = threading.Lock()
        self._stopped = False
        self.final: dict = {}            # the emulator's public state when it stopped (get still reads it)
        self._ending = None
        try:
            self.process = subprocess.Popen(
                [sys.executable, "-m", MODULE, str(theirs.fileno()), str(self.plant_state.fd)],
                pass_fds=(theirs.fileno(), self.plant_state.fd, *fds), stdin=subprocess.DEVNULL, close_fds=True)
        finally:
            theirs.close()
        self._conn = Connection(ours.detach())
        try:
            self._conn.send_bytes(pickle.dumps((target, plant_parts(plant), dict(kwargs or {}))))
            if not self._conn.poll(START_TIMEOUT_S):
                raise EmulatorFailed(f"{name}: the emulator process did not start within {START_TIMEOUT_S:g} s")
            reply = self._conn.recv()
        except (EOFError, OSError):
            reply = ("failed", f"{name}: the emulator process ended at start (exit code {self.process.poll()})")
        except BaseException:
            self._kill()
            raise
        if reply[0] != "ready":
            self._kill()
            raise EmulatorFailed(reply[1])
        self.info = reply[1]

    # --- requests -----------------------------------------------------------------------------
    def _request(self, op: str, name: str, *args):
        with self._lock:
            if self._stopped:
                if op == "get" and name in self.final:
                    return self.final[name]
                raise EmulatorFailed(f"the emulator process is stopped (asked {op} {name})")
            try:
                self._conn.send((op, name, args))
                reply = self._conn.recv()
            except (EOFError, OSError):
                raise EmulatorFailed(f"{self.name}: the emulator process died (exit code {self.process.poll()})") from None
        if reply[0] != "ok":
            raise EmulatorFailed(f"emulator: {reply[1]}")
        return reply[1]

    def call(self, method: str, *args):
        return self._request("call", method, *args)

    def get(self, attribute: str):
        return self._request("get", attribute)

    def set(self, attribute: str, value) -> None:
        self._request("set", attribute, value)

    def ending(self):
        """The RunEnded (PlantFell, PlantDiverged) with which the emulated plant ended the
        run, or None while it runs: read from the shared memory, asked only once it is set."""
        if not self.plant_state.ended:
            return None
        if self._ending is None:
            self._ending = self._request("ending", "")
        return self._ending

    def raise_ending(self) -> None:
        """Raise :meth:`ending` if the plant has ended the run: the emulator went silent with
        it, and the run ends with the plant's status (fell, diverged), not as a lost link."""
        ending = self.ending()
        if ending is not None:
            raise ending

    # --- life -----------------------------------------------------------------------------------
    @property
    def alive(self) -> bool:
        return self.process.poll() is None

    @property
    def running(self) -> bool:
        """Alive and not asked to stop: requests reach the emulator itself."""
        return self.alive and not self._stopped

    def stop(self) -> None:
        """Ask the child to stop its emulator and end; kill it if it does not. Idempotent."""
        with self._lock:
            if self._stopped:
                return
            self._stopped = True
            try:
                self._conn.send(("stop", "", ()))
                while self._conn.poll(STOP_TIMEOUT_S):
                    reply = self._conn.recv()
                    if reply[0] == "stopped":
                        self.final = reply[1] or {}
                        break
            except (EOFError, OSError):
                pass
            try:
                self.process.wait(STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                pass
            self._kill()

    def _kill(self) -> None:
        self._stopped = True
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(1.0)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        try:
            self._conn.close()
        except OSError:
            pass
        self.plant_state.close()

    def __del__(self):
        if not getattr(self, "_stopped", True) and hasattr(self, "process"):
            self._kill()

    def __enter__(self) -> "EmulatorProcess":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
