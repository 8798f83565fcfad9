"""`biped-adrc view`: saved runs in meshcat, side by side with their reference (the paper's Fig. 5)."""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

from biped_adrc.errors import ConfigError, UserError


def add_parser(sub) -> None:
    p = sub.add_parser("view", help="animate saved runs in meshcat (or write a static HTML page)",
                       description="Animate saved runs (simulate --log) in meshcat: the reference gait as a blue "
                                   "ghost, the first run in red, further runs in green, orange, ... side by side "
                                   "(the paper's Fig. 5), on the ground, with the contact forces as arrows. "
                                   "The page's control panel has the playback controls (Animations).")
    p.add_argument("runs", nargs="+", metavar="RUN", help="run log (.mcap or .npz); further runs are compared")
    p.add_argument("--html", metavar="OUT.html",
                   help="write a self-contained static page (meshcat's static export; opens in any browser "
                        "without a server) and exit")
    p.add_argument("--zmq-url", help="draw into a running meshcat server (e.g. tcp://127.0.0.1:6000, printed by "
                                     "meshcat-server) instead of starting one")
    p.add_argument("--port", type=int, help="port of the web page of the meshcat server started here "
                                            "(default: the first free one from 7000)")
    p.add_argument("--fps", type=float, default=50.0, help="frames per second of run time in the animation "
                                                           "(default 50)")
    p.add_argument("--spacing", type=float, default=0.6, help="distance between the robots along world y, m "
                                                              "(default 0.6; 0 overlays them as in Fig. 5)")
    p.add_argument("--force-scale", type=float, default=0.002, help="arrow length per newton of contact force, "
                                                                    "m/N (default 0.002)")
    p.add_argument("--no-reference", action="store_true", help="leave out the reference ghost")
    p.add_argument("--no-forces", action="store_true", help="leave out the contact-force arrows")
    p.add_argument("--once", action="store_true", help="play the animation once instead of looping")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.set_defaults(func=main)


def _check(args) -> None:
    for name, value, low in (("--fps", args.fps, 0.0), ("--force-scale", args.force_scale, 0.0)):
        if not (math.isfinite(value) and value > low):
            raise ConfigError(f"{name} {value}: must be a positive number")
    if not (math.isfinite(args.spacing) and args.spacing >= 0):
        raise ConfigError(f"--spacing {args.spacing}: must be a number >= 0 (metres)")
    if args.html and Path(args.html).is_dir():
        raise ConfigError("is a folder; give a file name such as run.html", args.html)


def load_runs(paths: list[str]) -> dict:
    """label -> RunLog; the label is the run's observer (as in Fig. 5), or its file name when
    two runs share an observer."""
    from biped_adrc.logs import open_log
    logs = []
    for path in paths:
        if not Path(path).is_file():
            raise ConfigError("run log not found (write one with 'biped-adrc simulate --log RUN.npz')", path)
        logs.append((path, open_log(path)))
    observers = [str(log.meta.get("plugins", {}).get("observer") or Path(p).stem) for p, log in logs]
    labels = observers if len(set(observers)) == len(observers) else [Path(p).stem for p, _ in logs]
    if len(set(labels)) != len(labels):
        labels = [f"{i + 1}_{label}" for i, label in enumerate(labels)]
    return dict(zip(labels, (log for _, log in logs)))


def main(args) -> int:
    _check(args)
    runs = load_runs(args.runs)
    from biped_adrc.visual import server
    from biped_adrc.visual.display_model import DisplayModel
    from biped_adrc.visual.review import Review
    from biped_adrc.visual.scene import RUN_COLOR_NAMES
    models = []
    for path, log in zip(args.runs, runs.values()):
        try:
            models.append(DisplayModel.from_meta(log.meta))
        except UserError as exc:
            raise UserError(f"{path}: the run's robot: {exc}") from None
    label = ", ".join(["reference (blue)"] * (not args.no_reference)
                      + [f"{name} ({RUN_COLOR_NAMES[i % len(RUN_COLOR_NAMES)]})" for i, name in enumerate(runs)])
    with server.connect(args.zmq_url, args.port) as session:
        review = Review(session.viewer, runs, reference=not args.no_reference, forces=not args.no_forces,
                        spacing=args.spacing, force_scale=args.force_scale, fps=args.fps, models=models)
        review.animate(loop=not args.once)
        if args.html:
            html = session.viewer.static_html()
            try:
                Path(args.html).parent.mkdir(parents=True, exist_ok=True)
                Path(args.html).write_text(html, encoding="utf-8")
            except OSError as exc:
                raise ConfigError(f"cannot write the page ({exc.strerror})", args.html) from None
            if not args.quiet:
                print(f"wrote {args.html} ({len(html) // 1024} KiB): {label}; "
                      f"{review.frames} frames at {args.fps:g} fps")
            return 0
        if not args.quiet:
            print(f"meshcat: {session.web_url}  ({label}; {review.frames} frames at {args.fps:g} fps)")
        return serve(session, args.quiet)


def serve(session, quiet: bool = False) -> int:
    """Keep a server started here (and so the page) alive until Ctrl-C; 0 at once otherwise."""
    if not session.owns_server:
        return 0
    if not quiet:
        print("serving the scene; press Ctrl-C to stop", file=sys.stderr)
    try:
        while session.process.poll() is None:
            time.sleep(0.5)
    except KeyboardInterrupt:
        return 0
    raise UserError("the meshcat server stopped")


# --- simulate --meshcat --------------------------------------------------------------------
def add_live_args(p) -> None:
    """The options of `simulate --meshcat`."""
    p.add_argument("--meshcat", action="store_true",
                   help="show the run live in meshcat (in real time), then keep it for playback; with a server "
                        "started here the run starts once a browser has opened the printed URL")
    p.add_argument("--zmq-url", help="with --meshcat: draw into a running meshcat server (tcp://...)")
    p.add_argument("--port", type=int, help="with --meshcat: port of the web page of the server started here")


def run_live(args, scenario, progress=None, log_path=None):
    """Build and run ``scenario`` drawn live in meshcat, then load the whole run for playback.

    Returns (exp, log, session); the session (its server) stays open for ``serve``."""
    from biped_adrc import loop
    from biped_adrc.scenario import build
    from biped_adrc.visual import server
    from biped_adrc.visual.live import LiveView
    from biped_adrc.visual.review import Review
    session = server.connect(args.zmq_url, args.port)
    try:
        exp = build(scenario)
        label = exp.names.get("observer", "run")
        live = LiveView(session.viewer, exp, label)
        quiet = getattr(args, "quiet", False)
        if not quiet:
            print(f"meshcat: {session.web_url}", flush=True)
        elif session.owns_server:          # the run waits for this page: say where it is
            print(f"meshcat: {session.web_url}", file=sys.stderr, flush=True)
        if session.owns_server:
            if not quiet:
                print("open it in a browser: the run starts when the page connects (Ctrl-C to stop)",
                      file=sys.stderr, flush=True)
            session.wait_for_browser()
        log = loop.run(exp, progress=progress, pacer=live, log_path=log_path)
        Review(session.viewer, {label: log}, models=[live.model]).animate()
    except BaseException:
        session.__exit__(*sys.exc_info())     # stops our server; a silent server becomes a UserError
        raise
    return exp, log, session
