"""Where the page looks from: a three-quarter side view of the robots' sagittal (x-z) plane.

meshcat 0.3's camera orbits the world origin (its orbit controls look at (0, 0, 0) whatever
``/Cameras/default`` is moved to), so the scene is shifted instead: ``/meshcat`` (every
object drawn), the grid and the axes move by -centre, and the robots' centre is where the
camera looks and turns about. The camera sits at ``/Cameras/default/rotated/<object>``, in
a frame rotated to three.js's y-up convention: a world offset (dx, dy, dz) is written there
as (dx, dz, -dy).

A run whose torso walks away is followed instead of framed whole: the same view direction
and distance at every frame, the target moving along world x with the torso (smoothed over
FOLLOW_WINDOW), the shift animated per frame (``shift_scene`` into an animation frame).
"""

from __future__ import annotations

import numpy as np

from .ground import add_ground

VIEW_DIRECTION = np.array([0.3, -1.0, 0.25])   # from the target towards the camera, world frame
FOV_DEG = 75.0          # meshcat's default camera: the vertical field of view
MIN_ASPECT = 4 / 3      # the narrowest window (width / height) the view is framed for
FILL = 0.85             # the points span at most this share of the window's height and width
MIN_DISTANCE = 0.5      # m
REACH = 0.5             # a run is followed this share of the anchor's size beyond it (within_reach)
FOLLOW_WINDOW = 1.0     # s: the moving average the followed torso's x is smoothed with (a stride)
SHIFTED = ("/meshcat", "/Grid", "/Axes")
BACKGROUND_TOP = [0.97, 0.97, 0.98]
BACKGROUND_BOTTOM = [0.80, 0.82, 0.86]


def look_at_points(viewer, points: np.ndarray) -> np.ndarray:
    """Bring all ``points`` (world, (p, 3)) into view; return their centre, now at the origin."""
    target, offset = _view(points)
    shift_scene(viewer, target)
    place_camera(viewer, offset)
    return target


def _view(points: np.ndarray, target=None) -> tuple[np.ndarray, np.ndarray]:
    """The target (the points' box centre unless given) and the camera's offset from it."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if target is None:
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        target = (lo + hi) / 2
    back = VIEW_DIRECTION / np.linalg.norm(VIEW_DIRECTION)
    return np.asarray(target, dtype=float), camera_distance(pts - target, back) * back


def shift_scene(target, centre: np.ndarray) -> None:
    """Move the scene by -``centre`` in ``target`` (the viewer or an animation frame): the
    camera looks at ``centre``."""
    shift = np.eye(4)
    shift[:3, 3] = -np.asarray(centre, dtype=float)
    for node in SHIFTED:
        target[node].set_transform(shift)


def place_camera(viewer, offset: np.ndarray) -> None:
    viewer["/Cameras/default/rotated/<object>"].set_property("position", [offset[0], offset[2], -offset[1]])


def camera_distance(points: np.ndarray, back: np.ndarray) -> float:
    """How far along ``back`` (unit, from the target at the origin) the camera must sit for
    every one of ``points`` to project inside FILL of a MIN_ASPECT window. A point at p
    lies p.back nearer than the target, and off the axis by p.up and p.right: it fits when
    |p.up| <= tan(FOV/2) FILL (d - p.back), and likewise sideways."""
    up = np.array([0.0, 0.0, 1.0]) - back[2] * back          # world z, square to the view axis
    up /= np.linalg.norm(up)
    right = np.cross(up, back)
    tan_up = FILL * np.tan(np.radians(FOV_DEG) / 2)
    tan_side = tan_up * MIN_ASPECT
    along = points @ back
    need = np.concatenate([np.abs(points @ up) / tan_up + along, np.abs(points @ right) / tan_side + along])
    return max(float(need.max()), MIN_DISTANCE)


def within_reach(points: np.ndarray, anchor: np.ndarray, grow: float = REACH) -> np.ndarray:
    """``points`` (p, 3) clipped to the box of ``anchor`` (a, 3) grown by ``grow`` of its
    largest side each way: a run that flies off (diverges) does not pull the view away."""
    lo, hi = anchor.min(axis=0), anchor.max(axis=0)
    margin = reach_margin(anchor, grow)
    pts = points[np.all(np.isfinite(points), axis=1)]
    return np.clip(pts, lo - margin, hi + margin)


def reach_margin(anchor: np.ndarray, grow: float = REACH) -> float:
    """How far beyond the box of ``anchor`` within_reach reaches: ``grow`` of its largest side."""
    return grow * float(np.max(anchor.max(axis=0) - anchor.min(axis=0)))


def walks_away(path_x: np.ndarray, anchor: np.ndarray, grow: float = REACH) -> bool:
    """Whether the x of ``path_x`` (a torso over the run) goes beyond the reach of ``anchor``
    (the robots' first poses): then one framing of the whole run leaves the robots small."""
    x = np.asarray(path_x, dtype=float)
    x = x[np.isfinite(x)]
    margin = reach_margin(anchor, grow)
    return bool(x.size) and bool(np.any(x < anchor[:, 0].min() - margin) or np.any(x > anchor[:, 0].max() + margin))


def smooth(x: np.ndarray, half: int) -> np.ndarray:
    """The moving average of ``x`` over 2 ``half`` + 1 samples, ``x`` mirrored through its
    end values beyond its ends: it starts at x[0] and ends at x[-1], and a steady walk
    passes unchanged."""
    x = np.asarray(x, dtype=float)
    half = min(int(half), x.size - 1)
    if half <= 0:
        return x.copy()
    padded = np.concatenate([2 * x[0] - x[half:0:-1], x, 2 * x[-1] - x[-2:-half - 2:-1]])
    return np.convolve(padded, np.ones(2 * half + 1) / (2 * half + 1), mode="valid")


def slab_under(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(centre, size) in x-y of the ground slab under ``points``: 0.75 m beyond them each side."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    return (hi[:2] + lo[:2]) / 2, hi[:2] - lo[:2] + 1.5


def frame_robots(viewer, points: np.ndarray, ground_height: float) -> np.ndarray:
    """A ground slab under the robots' ``points`` (world, (p, 3)) and the view on both;
    return the camera's target."""
    centre, size = slab_under(points)
    add_ground(viewer, ground_height, centre, size)
    return look_at_points(viewer, np.vstack([points, [[centre[0], centre[1], ground_height]]]))


def follow_robots(viewer, points: np.ndarray, centres: np.ndarray, ground_height: float) -> np.ndarray:
    """The view that follows: ``points`` (p, 3) are the robots relative to the followed x
    (``centres``, one per frame), over the whole run. The camera looks at the followed x and
    the middle of the points across and up, from far enough for all of them; the slab runs
    under the whole path. Return the target of every frame (frames, 3); the scene is
    shifted for the first."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    middle = (hi + lo) / 2
    start, end = float(np.min(centres)) + lo[0], float(np.max(centres)) + hi[0]
    add_ground(viewer, ground_height, [(start + end) / 2, middle[1]], [end - start + 1.5, hi[1] - lo[1] + 1.5])
    pts = np.vstack([points, [[0.0, middle[1], ground_height]]])
    middle = (pts.min(axis=0) + pts.max(axis=0)) / 2
    target, offset = _view(pts, [0.0, middle[1], middle[2]])
    targets = np.tile(target, (len(centres), 1))
    targets[:, 0] += centres
    shift_scene(viewer, targets[0])
    place_camera(viewer, offset)
    return targets


def light_background(viewer) -> None:
    """A pale background: the reference's blue stands out on it (meshcat's default is blue).
    The grid goes: the ground slab (ground.py) is the floor."""
    viewer["/Grid"].set_property("visible", False)
    viewer["/Background"].set_property("top_color", BACKGROUND_TOP)
    viewer["/Background"].set_property("bottom_color", BACKGROUND_BOTTOM)
