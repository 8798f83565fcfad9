"""`biped-adrc view`: saved runs in meshcat, side by side with their reference (the paper's Fig. 5)."""

from __future__ import annotations

import math
from pathlib import Path

from biped_adrc.core.errors import ConfigError, UserError
from biped_adrc.report import palette
from biped_adrc.report.runs import open_runs
from biped_adrc.visual.display_model import DisplayModel
from biped_adrc.visual.page import page_title, static_page

from .common import Progress, check_outputs, make_parent, serve, visual


def add_parser(sub) -> None:
    p = sub.add_parser("view", help="animate saved runs in meshcat (or write a static HTML page)",
                       description="Animate saved runs (simulate --log) in meshcat: the reference gait as a "
                                   "translucent blue ghost, the first run in red, further runs in green, orange, "
                                   "... side by side (the paper's Fig. 5; the colours of 'report'), on the ground, "
                                   "with the contact forces as arrows and footprints where the tips touched down. "
                                   "A run that walks away is followed by the camera. Runs are named "
                                   "observer+controller. The page's control panel has the playback controls "
                                   "(Animations).")
    p.add_argument("runs", nargs="+", metavar="RUN", help="run log (.mcap or .npz); further runs are compared")
    p.add_argument("--html", metavar="OUT.html",
                   help="write a self-contained static page (meshcat's static export, with a legend; opens in "
                        "any browser without a server) and exit")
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
    p.add_argument("--no-footprints", action="store_true",
                   help="leave out the footprints (a disc in the leg's colour where a tip touched down)")
    follow = p.add_mutually_exclusive_group()
    follow.add_argument("--follow", dest="follow", action="store_const", const=True, default=None,
                        help="the camera moves along with the first run's torso (default: when that torso walks "
                             "further than one view of the robots' first poses takes in, e.g. a walk of a few "
                             "metres; a run that stays in place is framed whole)")
    follow.add_argument("--no-follow", dest="follow", action="store_const", const=False,
                        help="frame the whole run from one place, however far the robots walk")
    p.add_argument("--once", action="store_true", help="play the animation once instead of looping")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.set_defaults(func=main)


def _check(args) -> None:
    for name, value, low in (("--fps", args.fps, 0.0), ("--force-scale", args.force_scale, 0.0)):
        if not (math.isfinite(value) and value > low):
            raise ConfigError(f"{name} {value}: must be a positive number")
    if not (math.isfinite(args.spacing) and args.spacing >= 0):
        raise ConfigError(f"--spacing {args.spacing}: must be a number >= 0 (metres)")
    check_outputs({"--html": args.html})


def load_runs(paths: list[str]) -> dict:
    """label -> RunLog, labelled as `report` labels them ('gpi+adrc', 'gpi+adrc (2)'; the
    file name for a run whose meta names no plugins)."""
    for path in paths:
        if not Path(path).is_file():
            raise ConfigError("run log not found (write one with 'biped-adrc simulate --log RUN.npz')", path)
    return open_runs(paths)[0]


def main(args) -> int:
    _check(args)
    runs = load_runs(args.runs)
    server, Review = visual("server", "view"), visual("review", "view").Review
    models = []
    for path, log in zip(args.runs, runs.values()):
        try:
            models.append(DisplayModel.from_meta(log.meta))
        except UserError as exc:
            raise UserError(f"{path}: the run's robot: {exc}") from None
    label = ", ".join([f"reference ({palette.REFERENCE_NAME})"] * (not args.no_reference)
                      + [f"{name} ({palette.run_color_name(i)})" for i, name in enumerate(runs)])
    bar = Progress("view", not args.quiet and bool(args.html))     # a page: scene, animation, export
    try:
        with server.connect(args.zmq_url, args.port) as session:
            bar(0.2)
            review = Review(session.viewer, runs, reference=not args.no_reference, forces=not args.no_forces,
                            spacing=args.spacing, force_scale=args.force_scale, fps=args.fps, models=models,
                            follow=args.follow, footprints=not args.no_footprints)
            bar(0.4)
            review.animate(loop=not args.once)
            bar(0.7)
            frames = f"{review.frames} frame{'s' * (review.frames != 1)} at {args.fps:g} fps"
            if args.html:
                html = static_page(session.viewer.static_html(), page_title(list(runs)), review.legend)
                make_parent(args.html)
                try:
                    Path(args.html).write_text(html, encoding="utf-8")
                except OSError as exc:
                    raise ConfigError(f"cannot write the page ({exc.strerror})", args.html) from None
                bar(1.0)
                bar.close()
                if not args.quiet:
                    print(f"wrote {args.html} ({len(html) // 1024} KiB): {label}; {frames}")
                return 0
            if not args.quiet:
                print(f"meshcat: {session.web_url}  ({label}; {frames})")
            return serve(session, args.quiet)
    finally:
        bar.close()
