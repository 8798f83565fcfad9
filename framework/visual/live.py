"""A run drawn while it runs: a pacer for ``loop.run`` that shows the plant and the reference
every few ticks, in real time.

The loop calls ``pacer.wait(k)`` before tick k; here that draws the plant's state at
t_k = k T (every ``every`` ticks) and waits for t_k on the wall clock, so that a run
that computes faster than real time can be watched. The simulator is free-running and
never reads the clock: waiting changes when a tick runs, not what it computes.
"""

from __future__ import annotations

import time

import numpy as np

from .arrows import ForceArrow
from .camera import frame_robots, light_background
from .display_model import DisplayModel
from .scene import REFERENCE_RGBA, Ghost, run_color

DRAW_RATE_HZ = 30.0


class LiveView:
    def __init__(self, viewer, exp, label: str = "run", spacing: float = 0.6, force_scale: float = 0.002,
                 real_time: bool = True, rate_hz: float = DRAW_RATE_HZ):
        from biped_adrc.logs.meta import run_meta
        ctx = exp.context
        self.viewer = viewer
        self.plant = ctx.plant
        self.reference = exp.reference
        self.period = ctx.period
        self.every = max(1, int(round(1.0 / (rate_hz * ctx.period))))
        self.real_time = real_time
        self.force_scale = force_scale
        self.model = DisplayModel.from_meta(run_meta(exp))
        viewer.delete()
        light_background(viewer)
        self.ref_ghost = Ghost(viewer, self.model, "reference", REFERENCE_RGBA, 0.0)
        self.run_ghost = Ghost(viewer, self.model, label.replace("/", "_"), run_color(0), -spacing)
        self.arrows = [ForceArrow(viewer, f"forces/{self.run_ghost.name}/{k}") for k in range(len(self.model.tip_frames))]
        q0 = self._run_q()
        points = np.vstack([self.ref_ghost.world_points(self._reference_q(0.0)), self.run_ghost.world_points(q0)])
        frame_robots(viewer, points, self.model.ground_height)
        self.t0: float | None = None
        self.drawn = 0

    def _run_q(self) -> np.ndarray:
        return self.model.pin_q(self.plant.q) if self.plant is not None else self.model.q_rest

    def _reference_q(self, t: float) -> np.ndarray:
        return self.model.pin_q(np.array(self.reference.at(t).q, dtype=float))

    def draw(self, t: float) -> None:
        q = self._run_q()
        self.run_ghost.display(self.viewer, q)
        self.ref_ghost.display(self.viewer, self._reference_q(t))
        if self.plant is not None and len(self.arrows):
            forces = np.asarray(self.plant.tip_forces, dtype=float).reshape(-1, 3)
            for arrow, origin, force in zip(self.arrows, self.run_ghost.tip_positions(q), forces):
                arrow.show(self.viewer, origin, force, self.force_scale)
        self.drawn += 1

    def wait(self, k: int) -> float:
        """Draw every ``every`` ticks; then wait for tick k's time. Returns the lateness, s."""
        if k % self.every == 0:
            self.draw(k * self.period)
        now = time.perf_counter()
        if self.t0 is None:
            self.t0 = now
        if not self.real_time:
            return 0.0
        ahead = self.t0 + k * self.period - now
        if ahead > 0:
            time.sleep(ahead)
        return max(0.0, -ahead)
