"""Where the page looks from: a three-quarter side view of the robots' sagittal (x-z) plane.

meshcat 0.3's camera orbits the world origin (its orbit controls look at (0, 0, 0) whatever
``/Cameras/default`` is moved to), so the scene is shifted instead: ``/meshcat`` (every
object drawn), the grid and the axes move by -centre, and the robots' centre is where the
camera looks and turns about. The camera sits at ``/Cameras/default/rotated/<object>``, in
a frame rotated to three.js's y-up convention: a world offset (dx, dy, dz) is written there
as (dx, dz, -dy).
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
BACKGROUND_TOP = [0.97, 0.97, 0.98]
BACKGROUND_BOTTOM = [0.80, 0.82, 0.86]


def look_at_points(viewer, points: np.ndarray) -> np.ndarray:
    """Bring all ``points`` (world, (p, 3)) into view; return their centre, now at the origin."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    target = (lo + hi) / 2
    back = VIEW_DIRECTION / np.linalg.norm(VIEW_DIRECTION)
    offset = camera_distance(pts - target, back) * back
    shift = np.eye(4)
    shift[:3, 3] = -target
    for node in ("/meshcat", "/Grid", "/Axes"):
        viewer[node].set_transform(shift)
    viewer["/Cameras/default/rotated/<object>"].set_property("position", [offset[0], offset[2], -offset[1]])
    return target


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
    margin = grow * float(np.max(hi - lo))
    pts = points[np.all(np.isfinite(points), axis=1)]
    return np.clip(pts, lo - margin, hi + margin)


def frame_robots(viewer, points: np.ndarray, ground_height: float) -> None:
    """A ground slab under the robots' ``points`` (world, (p, 3)), 0.75 m beyond them each
    side, and the view on both."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre = (hi + lo) / 2
    add_ground(viewer, ground_height, centre[:2], hi[:2] - lo[:2] + 1.5)
    look_at_points(viewer, np.vstack([points, [[centre[0], centre[1], ground_height]]]))


def light_background(viewer) -> None:
    """A pale background: the reference's blue stands out on it (meshcat's default is blue).
    The grid goes: the ground slab (ground.py) is the floor."""
    viewer["/Grid"].set_property("visible", False)
    viewer["/Background"].set_property("top_color", BACKGROUND_TOP)
    viewer["/Background"].set_property("bottom_color", BACKGROUND_BOTTOM)
