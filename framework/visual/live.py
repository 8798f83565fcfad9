"""A run drawn while it runs: a per-tick hook of ``loop.run`` (loop.TickHook) that shows the
robot and the reference every few ticks.

It draws what the tick measured -- the true state when the transport knows it (the
simulator), else the measured positions -- next to the tick's reference; it never waits.
To watch a simulation at the speed it would happen, run the simulator on the ``realtime``
clock (``simulate --meshcat`` does): the loop then paces it, which changes when a tick
runs, not what it computes.

A run whose torso walks out of reach of the first framing is followed from then on, as a
replay is (camera.py): the view keeps its direction and distance and moves along x with the
torso (within reach of the reference's torso, so that a run that flies off does not take it
along), smoothed by a critically damped alpha-beta filter -- the causal counterpart of the
replay's moving average over FOLLOW_WINDOW: it predicts with the torso's speed, so a steady
walk is followed without lag, and a stride's sway is filtered out -- and the ground slab is
moved along under it.
"""

from __future__ import annotations

import numpy as np

from .arrows import ForceArrow
from .camera import FOLLOW_WINDOW, frame_robots, light_background, reach_margin, shift_scene, slab_under, walks_away
from .display_model import DisplayModel
from .ground import add_ground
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
        self.anchor = np.vstack([self.ref_ghost.world_points(ref0), self.run_ghost.world_points(q0)])
        self.target = frame_robots(viewer, self.anchor, self.model.ground_height)
        self.margin = reach_margin(self.anchor)                           # how far the first framing reaches
        self.slab = slab_under(self.anchor)                                # (centre, size), as frame_robots laid it
        self.dt = self.every * exp.context.period                          # s between draws
        self.alpha = min(1.0, self.dt / (FOLLOW_WINDOW / 2))
        self.beta = self.alpha ** 2 / (2.0 - self.alpha)                    # critically damped
        self.offset = self.target[0] - self.run_ghost.torso_position(q0)[0]
        self.speed = 0.0                                                    # the followed x's, m/s
        self.following = False

    def on_tick(self, k: int, meas, tick) -> None:
        if k % self.every:
            return
        seen = meas.true_q if meas.true_q is not None else meas.q
        if not np.all(np.isfinite(seen)):
            return
        q = self.model.pin_q(np.asarray(seen, dtype=float))
        ref = self.model.pin_q(np.asarray(tick.ref.q, dtype=float))
        self._follow(q, ref)
        self.run_ghost.display(self.viewer, q)
        self.ref_ghost.display(self.viewer, ref)
        if meas.tip_forces is not None and len(self.arrows):
            forces = np.asarray(meas.tip_forces, dtype=float).reshape(-1, 3)
            for arrow, origin, force in zip(self.arrows, self.run_ghost.tip_positions(q), forces):
                arrow.show(self.viewer, origin, force, self.force_scale)
        self.drawn += 1

    def _follow(self, q: np.ndarray, ref: np.ndarray) -> None:
        """Move the view along x with the run's torso once it has walked out of reach."""
        ref_x = self.ref_ghost.torso_position(ref)[0]
        x = float(np.clip(self.run_ghost.torso_position(q)[0], ref_x - self.margin, ref_x + self.margin))
        if not self.following:
            self.following = walks_away(np.array([x]), self.anchor)
            if not self.following:
                return
        predicted = self.target[0] + self.speed * self.dt
        residual = x + self.offset - predicted
        self.target[0] = predicted + self.alpha * residual
        self.speed += self.beta * residual / self.dt
        shift_scene(self.viewer, self.target)
        centre, size = self.slab
        if abs(self.target[0] - centre[0]) > size[0] / 4:                 # the slab goes along
            centre = np.array([self.target[0], centre[1]])
            add_ground(self.viewer, self.model.ground_height, centre, size)
            self.slab = (centre, size)


def review(session, run, live: LiveView) -> None:
    """After a live run: the whole run loaded into the same page for playback."""
    Review(session.viewer, {run.label: run.log}, models=[live.model]).animate()
