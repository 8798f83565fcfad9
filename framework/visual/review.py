"""Saved runs side by side in meshcat, as the paper's Fig. 5: the reference gait (a
translucent blue ghost), then each run (red, green, ...: biped_adrc.palette), on the
ground, with the contact forces as arrows.

The first run's clock is the timeline; another run is shown at its own row for the same
time and holds its last pose once it has ended (a diverged or stopped run). The reference
ghost follows the first run's q_ref (the reference of eq. 13). The camera frames every
robot over the whole run, a run that flies off (diverges) only as far as camera.within_reach.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import animation
from .arrows import ForceArrow
from .camera import frame_robots, light_background, within_reach
from .display_model import DisplayModel
from .scene import REFERENCE_RGBA, Ghost, run_color

SPACING = 0.6          # m between lanes (world y)
FORCE_SCALE = 0.002    # m per N: the biped's weight (~118 N) is a 0.24 m arrow
FPS = 50.0


@dataclass
class Track:
    """One robot over the timeline: its label, Pinocchio q per frame, tip forces per frame (or None)."""

    label: str
    ghost: Ghost
    q: np.ndarray
    forces: np.ndarray | None = None
    arrows: list[ForceArrow] = field(default_factory=list)


class Review:
    def __init__(self, viewer, runs: dict[str, object], reference: bool = True, forces: bool = True,
                 spacing: float = SPACING, force_scale: float = FORCE_SCALE, fps: float = FPS,
                 models: list[DisplayModel] | None = None):
        """``runs``: label -> RunLog (arrays t, q_true, q_ref, tip_forces; meta as logged);
        ``models``: their robots, when already rebuilt (DisplayModel.from_meta)."""
        if not runs:
            raise ValueError("no runs to show")
        self.viewer = viewer
        self.fps = float(fps)
        self.force_scale = float(force_scale)
        logs = list(runs.values())
        first = logs[0]
        t = np.asarray(first["t"], dtype=float)
        self.rows = animation.frame_ticks(t, self.fps)
        self.times = t[self.rows] - (t[0] if t.size else 0.0)
        models = models or [DisplayModel.from_meta(log.meta) for log in logs]
        viewer.delete()                               # a reused server keeps an older scene
        light_background(viewer)
        self.tracks: list[Track] = []
        lane = 0
        if reference:
            ghost = Ghost(viewer, models[0], "reference", REFERENCE_RGBA, 0.0)
            self.tracks.append(Track("reference", ghost, self._pin_rows(models[0], first["q_ref"], self.rows)))
            lane += 1
        for i, (label, log) in enumerate(runs.items()):
            rows = _rows_at(np.asarray(log["t"], dtype=float), t[self.rows]) if i else self.rows
            ghost = Ghost(viewer, models[i], _node_name(label), run_color(i), -lane * spacing)
            track = Track(label, ghost, self._pin_rows(models[i], log["q_true"], rows))
            if forces and "tip_forces" in log.arrays and len(models[i].tip_frames):
                f = np.asarray(log["tip_forces"], dtype=float)[rows]
                if f.shape[1] == len(models[i].tip_frames):
                    track.forces = f
                    track.arrows = [ForceArrow(viewer, f"forces/{ghost.name}/{k}")
                                    for k in range(f.shape[1])]
            self.tracks.append(track)
            lane += 1
        frame_robots(viewer, self._framed(reference), models[0].ground_height)
        self.show(viewer, 0)

    def _framed(self, reference: bool) -> np.ndarray:
        """What the camera takes in: every robot over the whole run, as far as it stays
        within reach of the anchor (every robot's first pose and the reference's every pose)."""
        every = [np.vstack([tr.ghost.world_points(q) for q in tr.q]) for tr in self.tracks]
        anchor = [tr.ghost.world_points(tr.q[0]) for tr in self.tracks]
        if reference:
            anchor.append(every[0])
        anchor = np.vstack(anchor)
        return np.vstack([anchor, within_reach(np.vstack(every), anchor)])

    @property
    def frames(self) -> int:
        return len(self.rows)

    @property
    def legend(self) -> list[tuple[str, tuple]]:
        """(label, rgba) of each robot on the page, the reference first when it is shown."""
        return [(tr.label, tr.ghost.rgba) for tr in self.tracks]

    @staticmethod
    def _pin_rows(model: DisplayModel, q_logged: np.ndarray, rows: np.ndarray) -> np.ndarray:
        q = np.asarray(q_logged, dtype=float)
        return np.array([model.pin_q(q[r]) for r in rows])

    def show(self, target, frame: int, animated: bool = False) -> None:
        """Pose every robot and arrow at ``frame`` into ``target`` (viewer or animation frame)."""
        for tr in self.tracks:
            q = tr.q[frame]
            tr.ghost.display(target, q)
            if tr.forces is not None:
                tips = tr.ghost.tip_positions(q)
                for arrow, origin, force in zip(tr.arrows, tips, tr.forces[frame]):
                    arrow.show(target, origin, force, self.force_scale, animated=animated)

    def animate(self, loop: bool = True) -> None:
        """Send the whole run as one meshcat animation (with the page's playback controls)."""
        anim = animation.build(self.viewer, self.frames, self.fps,
                               lambda target, f: self.show(target, f, animated=True))
        animation.play(self.viewer, anim, loop=loop)


def _rows_at(t: np.ndarray, times: np.ndarray) -> np.ndarray:
    """The last row of ``t`` at or before each of ``times`` (the first row before it starts)."""
    rows = np.searchsorted(t, times + 1e-9, side="right") - 1
    return np.clip(rows, 0, max(t.size - 1, 0))


def _node_name(label: str) -> str:
    """A meshcat path element: no '/' (it separates nodes)."""
    return label.replace("/", "_").strip() or "run"
