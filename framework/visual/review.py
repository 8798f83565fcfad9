"""Saved runs side by side in meshcat, as the paper's Fig. 5: the reference gait (a
translucent blue ghost), then each run (red, green, ...: biped_adrc.report.palette), on the
ground, with the contact forces as arrows.

The first run's clock is the timeline; another run is shown at its own row for the same
time and holds its last pose once it has ended (a diverged or stopped run). The reference
ghost follows the first run's q_ref (the reference of eq. 13). The camera frames every
robot over the whole run, a run that flies off (diverges) only as far as camera.within_reach.
A run that walks away (the first run's torso leaves the reach of the robots' first poses)
is followed instead: the view moves along x with that torso, smoothed, as far as it stays
within reach of the reference's torso. Each run leaves footprints where its tips touch down.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import animation
from .arrows import ForceArrow
from .camera import (FOLLOW_WINDOW, follow_robots, frame_robots, light_background, reach_margin, shift_scene, smooth,
                     walks_away, within_reach)
from .display_model import DisplayModel
from .footprints import FootprintMarks, place, touchdowns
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
    footprints: FootprintMarks | None = None


class Review:
    def __init__(self, viewer, runs: dict[str, object], reference: bool = True, forces: bool = True,
                 spacing: float = SPACING, force_scale: float = FORCE_SCALE, fps: float = FPS,
                 models: list[DisplayModel] | None = None, follow: bool | None = None, footprints: bool = True):
        """``runs``: label -> RunLog (arrays t, q_true, q_ref, tip_forces; meta as logged);
        ``models``: their robots, when already rebuilt (DisplayModel.from_meta); ``follow``:
        the camera follows the first run's torso (True), frames the whole run (False), or
        follows when that torso walks away (None)."""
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
            if footprints and "tip_forces" in log.arrays and len(models[i].tip_frames):
                track.footprints = self._footprints(viewer, ghost, log, rows)
            self.tracks.append(track)
            lane += 1
        ground = models[0].ground_height
        centres = self._followed(reference)
        self.follow = walks_away(centres, self._anchor(False)) if follow is None else bool(follow)
        if self.follow:
            centres = smooth(centres, round(FOLLOW_WINDOW * self.fps / 2))
            self.targets = follow_robots(viewer, self._framed(reference, centres), centres, ground)
        else:
            self.targets = np.tile(frame_robots(viewer, self._framed(reference), ground), (self.frames, 1))
        self.show(viewer, 0)

    def _footprints(self, viewer, ghost: Ghost, log, rows: np.ndarray) -> FootprintMarks | None:
        """The footprints of a run shown at log ``rows`` (one per frame)."""
        forces = np.asarray(log["tip_forces"], dtype=float)
        model = ghost.model
        if forces.ndim != 3 or forces.shape[1] != len(model.tip_frames):
            return None
        q_true = np.asarray(log["q_true"], dtype=float)
        y = np.asarray(log["y"], dtype=float) if "y" in log.arrays else None

        def tips_at(row: int):
            q = q_true[row]
            if not np.all(np.isfinite(q)):
                if y is None or not np.all(np.isfinite(y[row])):
                    return None
                q = y[row]
            return ghost.tip_positions(model.pin_q(q))

        prints = place(touchdowns(forces), tips_at, model.ground_height)
        shown = []
        for fp in prints:
            frame = int(np.searchsorted(rows, fp.row, side="left"))
            if frame < len(rows):                     # a touchdown after the timeline's end is not shown
                fp.frame = frame
                shown.append(fp)
        tips = [model.model.frames[f].name for f in model.tip_frames]
        return FootprintMarks(viewer, ghost.name, shown, model.tip_colors(), tips, self.frames)

    def _anchor(self, reference: bool, centres: np.ndarray | None = None) -> np.ndarray:
        """Every robot's first pose, and the reference's every pose (relative to ``centres``)."""
        x0 = 0.0 if centres is None else centres[0]
        anchor = [tr.ghost.world_points(tr.q[0]) - [x0, 0.0, 0.0] for tr in self.tracks]
        if reference:
            anchor.append(self._every(self.tracks[0], centres))
        return np.vstack(anchor)

    @staticmethod
    def _every(track: Track, centres: np.ndarray | None = None) -> np.ndarray:
        """A robot's points over the whole run (relative to ``centres``, one x per frame)."""
        shift = np.zeros(len(track.q)) if centres is None else centres
        return np.vstack([track.ghost.world_points(q) - [dx, 0.0, 0.0] for q, dx in zip(track.q, shift)])

    def _followed(self, reference: bool) -> np.ndarray:
        """The x the camera follows at each frame: the first run's torso, within reach of the
        reference's torso (so that a run that flies off does not take the view along)."""
        run = self.tracks[1 if reference else 0]
        x = np.array([run.ghost.torso_position(q)[0] for q in run.q])
        if reference:
            ref = np.array([self.tracks[0].ghost.torso_position(q)[0] for q in self.tracks[0].q])
            margin = reach_margin(self._anchor(False))
            x = np.clip(x, ref - margin, ref + margin)
        return x

    def _framed(self, reference: bool, centres: np.ndarray | None = None) -> np.ndarray:
        """What the camera takes in: every robot over the whole run, as far as it stays
        within reach of the anchor (every robot's first pose and the reference's every pose);
        relative to the followed x of each frame when following (``centres``)."""
        anchor = self._anchor(reference, centres)
        every = np.vstack([self._every(tr, centres) for tr in self.tracks])
        return np.vstack([anchor, within_reach(every, anchor)])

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
        if animated and self.follow:
            shift_scene(target, self.targets[frame])
        for tr in self.tracks:
            q = tr.q[frame]
            tr.ghost.display(target, q)
            if tr.footprints is not None:
                tr.footprints.show(target, frame, animated=animated)
            if tr.forces is not None:
                tips = tr.ghost.tip_positions(q)
                for arrow, origin, force in zip(tr.arrows, tips, tr.forces[frame]):
                    arrow.show(target, origin, force, self.force_scale, animated=animated)

    @property
    def footprints(self) -> dict[str, list]:
        """label -> the run's footprints (footprints.Footprint: row, tip, position, frame)."""
        return {tr.label: tr.footprints.prints for tr in self.tracks if tr.footprints is not None}

    def animate(self, loop: bool = True):
        """Send the whole run as one meshcat animation (with the page's playback controls);
        return it (meshcat.animation.Animation)."""
        anim = animation.build(self.viewer, self.frames, self.fps,
                               lambda target, f: self.show(target, f, animated=True))
        animation.play(self.viewer, anim, loop=loop)
        return anim


def _rows_at(t: np.ndarray, times: np.ndarray) -> np.ndarray:
    """The last row of ``t`` at or before each of ``times`` (the first row before it starts)."""
    rows = np.searchsorted(t, times + 1e-9, side="right") - 1
    return np.clip(rows, 0, max(t.size - 1, 0))


def _node_name(label: str) -> str:
    """A meshcat path element: no '/' (it separates nodes)."""
    return label.replace("/", "_").strip() or "run"
