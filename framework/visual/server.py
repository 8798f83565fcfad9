"""The meshcat server a scene is drawn into: a running one (``zmq_url``) or one started here.

meshcat's client blocks for ever on a server that does not answer, and its own launcher
prints the server's output and raises on a port that is taken; both become one-line
UserErrors here that say what to do. A started server is this module run as a program
(``python -m biped_adrc.visual.server [--port N]``): meshcat's ZMQ/WebSocket bridge, with
the page on port N when asked (meshcat's own launcher cannot choose that port).
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import errno
import io
import os
import select
import subprocess
import sys
import time

import meshcat
import zmq
from meshcat.servers.zmqserver import ZMQWebSocketBridge

from biped_adrc.core.errors import UserError

PROBE_TIMEOUT_S = 2.0      # a meshcat server answers its "url" request in milliseconds
START_TIMEOUT_S = 30.0
REPLY_TIMEOUT_S = 20.0     # one command (a long animation is a few MB)
EXIT_PORT_BUSY = 3


class MeshcatSession:
    """A ``meshcat.Visualizer`` and, when it was started here, the server process behind it.

    A context manager: leaving it stops that server, and turns a server that stopped
    answering mid-way (zmq.Again) into a UserError.
    """

    def __init__(self, viewer, web_url: str, zmq_url: str, process: subprocess.Popen | None):
        self.viewer = viewer
        self.web_url = web_url
        self.zmq_url = zmq_url
        self.process = process

    @property
    def owns_server(self) -> bool:
        return self.process is not None

    def wait_for_browser(self) -> None:
        """Block until a browser has the page open (Ctrl-C interrupts)."""
        sock = self.viewer.window.zmq_socket
        sock.send(b"wait")
        while not sock.poll(250):
            if self.process is not None and self.process.poll() is not None:
                raise UserError("the meshcat server stopped while waiting for a browser")
        sock.recv()

    def close(self) -> None:
        if self.process is not None:
            _stop(self.process)
        self.process = None

    def __enter__(self) -> "MeshcatSession":
        return self

    def __exit__(self, kind, exc, tb) -> None:
        self.close()
        import zmq
        if kind is not None and issubclass(kind, zmq.Again):
            raise UserError(f"the meshcat server at {self.zmq_url} stopped answering "
                            f"(no reply in {REPLY_TIMEOUT_S:.0f} s); start it again and retry") from None


def connect(zmq_url: str | None = None, port: int | None = None) -> MeshcatSession:
    """Draw into the server at ``zmq_url``, or start one (its page on ``port``, or a free one)."""
    if zmq_url is not None and port is not None:
        raise UserError("--zmq-url and --port exclude each other: --zmq-url uses a running meshcat "
                        "server, --port starts one")
    process = None
    if zmq_url is None:
        process, zmq_url, web_url = start_server(port)
    else:
        web_url = probe(zmq_url)
    try:
        viewer = _visualizer(zmq_url)
    except BaseException:
        if process is not None:
            process.kill()
            process.wait()
        raise
    return MeshcatSession(viewer, web_url, zmq_url, process)


def probe(zmq_url: str) -> str:
    """The web URL of the meshcat server at ``zmq_url``; a UserError when none answers."""
    import zmq
    sock = zmq.Context.instance().socket(zmq.REQ)
    sock.setsockopt(zmq.LINGER, 0)
    try:
        try:
            sock.connect(zmq_url)
        except zmq.ZMQError as exc:
            raise UserError(f"--zmq-url {zmq_url}: not a ZeroMQ address ({exc}); "
                            "give one like tcp://127.0.0.1:6000") from None
        sock.send(b"url")
        if not sock.poll(int(PROBE_TIMEOUT_S * 1000)):
            raise UserError(f"no meshcat server answers at {zmq_url} (waited {PROBE_TIMEOUT_S:.0f} s): "
                            "start one with 'meshcat-server' and pass the zmq_url it prints, "
                            "or leave out --zmq-url to start one")
        return sock.recv().decode("utf-8")
    finally:
        sock.close()


def _visualizer(zmq_url: str):
    with contextlib.redirect_stdout(io.StringIO()):      # it prints its URL; we print ours
        viewer = meshcat.Visualizer(zmq_url=zmq_url)
    viewer.window.zmq_socket.setsockopt(zmq.RCVTIMEO, int(REPLY_TIMEOUT_S * 1000))
    viewer.window.zmq_socket.setsockopt(zmq.LINGER, 0)
    return viewer


def start_server(port: int | None = None) -> tuple[subprocess.Popen, str, str]:
    """Start a meshcat server; (process, zmq_url, web_url)."""
    if port is not None and not (0 < port < 65536):
        raise UserError(f"--port {port}: must be a TCP port, 1 to 65535")
    args = [sys.executable, "-u", "-m", "biped_adrc.visual.server", "--parent", str(os.getpid())]
    if port is not None:
        args += ["--port", str(port)]
    proc = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)     # a Ctrl-C meant for us is not the server's
    atexit.register(_stop, proc)       # never outlive us: it runs in a session of its own
    try:
        found, timed_out = _read_urls(proc)
    except BaseException:                                 # Ctrl-C while it starts
        proc.kill()
        proc.wait()
        raise
    if len(found) == 2:
        return proc, found["zmq_url"], found["web_url"]
    if timed_out:
        proc.kill()
        proc.wait()
        raise UserError(f"the meshcat server did not report its address within {START_TIMEOUT_S:.0f} s; "
                        "the machine may be overloaded: retry, or start 'meshcat-server' and pass --zmq-url")
    code = proc.wait()
    said = proc.stderr.read().decode("utf-8", "replace").strip().splitlines()
    if code == EXIT_PORT_BUSY:
        raise UserError(f"--port {port}: the port is busy (another program, or a meshcat server, listens "
                        "there): pick another --port, leave --port out to take a free one, or use a running "
                        "meshcat server with --zmq-url")
    raise UserError(f"the meshcat server did not start (exit status {code}"
                    + (f": {said[-1]}" if said else "") + "); check that the 'meshcat' package is installed")


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.kill()
        proc.wait()


def _read_urls(proc: subprocess.Popen) -> tuple[dict[str, str], bool]:
    """The ``zmq_url=`` and ``web_url=`` lines the server prints once it listens, and
    whether it said neither in time (False: it said both, or exited)."""
    found: dict[str, str] = {}
    deadline = time.monotonic() + START_TIMEOUT_S
    pending = b""
    while len(found) < 2:
        left = deadline - time.monotonic()
        if left <= 0 or not select.select([proc.stdout], [], [], left)[0]:
            return found, True
        chunk = os.read(proc.stdout.fileno(), 4096)
        if not chunk:
            break                                         # it exited
        pending += chunk
        *lines, pending = pending.split(b"\n")
        for line in lines:
            key, _, value = line.decode("utf-8", "replace").strip().partition("=")
            if key in ("zmq_url", "web_url"):
                found[key] = value
    return found, False


def main(argv: list[str] | None = None) -> int:
    """The server process: meshcat's bridge, reporting its URLs on stdout as meshcat-server does."""
    class Bridge(ZMQWebSocketBridge):
        def wait_for_websockets(self):
            # meshcat answers "wait" on the raw socket from a timer, outside the stream's
            # handler: the stream then misses the client's next request and the client
            # hangs. Answering through the stream keeps its event state right.
            if self.websocket_pool:
                self.zmq_stream.send(b"ok")
            else:
                self.ioloop.call_later(0.1, self.wait_for_websockets)

    p = argparse.ArgumentParser(prog="python -m biped_adrc.visual.server")
    p.add_argument("--port", type=int, help="port of the web page (default: the first free one from 7000)")
    p.add_argument("--parent", type=int, help="exit when the process with this id has ended")
    args = p.parse_args(argv)
    try:
        bridge = Bridge(port=args.port)
    except OSError as exc:
        if exc.errno == errno.EADDRINUSE:
            print(f"port {args.port} is busy", file=sys.stderr)
            return EXIT_PORT_BUSY
        raise
    print(f"zmq_url={bridge.zmq_url}")
    print(f"web_url={bridge.web_url}", flush=True)
    # Nobody reads the pipes from here on: the bridge's per-browser messages must not fill them.
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.dup2(devnull, 2)
    if args.parent is not None:
        # However the parent ends (a kill, a crash: no atexit), the server does not outlive it.
        from tornado.ioloop import PeriodicCallback
        PeriodicCallback(lambda: os.getppid() != args.parent and bridge.ioloop.stop(), 500).start()
    bridge.run()
    return 0


if __name__ == "__main__":
    sys.exit(main())
