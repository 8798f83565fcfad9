"""A run drawn while it runs: a per-tick hook of ``loop.run`` (loop.TickHook) that shows the
robot and the reference every few ticks.

It draws what the tick measured -- the true state when the transport knows it (the
simulator), else the measured positions -- next to the tick's reference; it never waits.
To watch a simulation at the speed it would happen, run the simulator on the ``realtime``
clock (``simulate --meshcat`` does): the loop then paces it, which changes when a tick
runs, not what it computes.
"""

from __future__ import annotations

import numpy as np

from .arrows import ForceArrow
from .camera import frame_robots, light_background
from .display_model import DisplayModel
from .review import Review
from .scene import REFERENCE_RGBA, Ghost, run_color

DRAW_RATE_HZ = 30.0


class LiveView:
    def __init__(self, viewer, label: str = "run", spacing: float = 0.6, force_scale: float = 0.002,
                 rate_hz: float = DRAW_RATE_HZ):
        self.viewer = viewer
        self.label = label
        self.spacing = spacing
        self.force_scale = force_scale
        self.rate_hz = rate_hz
        self.model: DisplayModel | None = None
        self.drawn = 0

    def on_start(self, exp, meta: dict) -> None:
        """The scene for ``exp`` (its run log's ``meta``): the ground, a ghost each for the
        reference and the run, the contact-force arrows, the camera on both."""
        viewer = self.viewer
        self.model = DisplayModel.from_meta(meta)
        self.every = max(1, int(round(1.0 / (self.rate_hz * exp.context.period))))
        viewer.delete()
        light_background(viewer)
        self.ref_ghost = Ghost(viewer, self.model, "reference", REFERENCE_RGBA, 0.0)
        self.run_ghost = Ghost(viewer, self.model, self.label.replace("/", "_"), run_color(0), -self.spacing)
        self.arrows = [ForceArrow(viewer, f"forces/{self.run_ghost.name}/{k}") for k in range(len(self.model.tip_frames))]
        q0 = self.model.pin_q(np.asarray(exp.q0, dtype=float))
        ref0 = self.model.pin_q(np.asarray(exp.reference.at(0.0).q, dtype=float))
        points = np.vstack([self.ref_ghost.world_points(ref0), self.run_ghost.world_points(q0)])
        frame_robots(viewer, points, self.model.ground_height)

    def on_tick(self, k: int, meas, tick) -> None:
        if k % self.every:
            return
        seen = meas.true_q if meas.true_q is not None else meas.q
        if not np.all(np.isfinite(seen)):
            return
        q = self.model.pin_q(np.asarray(seen, dtype=float))
        self.run_ghost.display(self.viewer, q)
        self.ref_ghost.display(self.viewer, self.model.pin_q(np.asarray(tick.ref.q, dtype=float)))
        if meas.tip_forces is not None and len(self.arrows):
            forces = np.asarray(meas.tip_forces, dtype=float).reshape(-1, 3)
            for arrow, origin, force in zip(self.arrows, self.run_ghost.tip_positions(q), forces):
                arrow.show(self.viewer, origin, force, self.force_scale)
        self.drawn += 1


def review(session, run, live: LiveView) -> None:
    """After a live run: the whole run loaded into the same page for playback."""
    Review(session.viewer, {run.label: run.log}, models=[live.model]).animate()
