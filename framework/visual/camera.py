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
FOV_DEG = 75.0                                   # meshcat's default camera
MARGIN = 1.7
BACKGROUND_TOP = [0.97, 0.97, 0.98]
BACKGROUND_BOTTOM = [0.80, 0.82, 0.86]


def look_at_points(viewer, points: np.ndarray) -> np.ndarray:
    """Bring all ``points`` (world, (p, 3)) into view; return their centre, now at the origin."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    target = (lo + hi) / 2
    radius = max(float(np.linalg.norm(hi - lo)) / 2, 0.3)
    distance = MARGIN * radius / np.tan(np.radians(FOV_DEG) / 2)
    offset = distance * VIEW_DIRECTION / np.linalg.norm(VIEW_DIRECTION)
    shift = np.eye(4)
    shift[:3, 3] = -target
    for node in ("/meshcat", "/Grid", "/Axes"):
        viewer[node].set_transform(shift)
    viewer["/Cameras/default/rotated/<object>"].set_property("position", [offset[0], offset[2], -offset[1]])
    return target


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
