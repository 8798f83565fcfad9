"""The ground plane the contact model pushes on ([contact] ground_height, world z = h)."""

from __future__ import annotations

import meshcat.geometry as mg
import numpy as np

GROUND_RGB = 0xB8B2A6
THICKNESS = 0.02        # m
BELOW = 1e-3            # m: its top sits just under h, so meshcat's grid at z = 0 stays visible


def add_ground(viewer, height: float, center_xy, size_xy) -> None:
    """A slab under the robots, ``size_xy`` (m) wide around ``center_xy``."""
    viewer["ground"].set_object(mg.Box([float(size_xy[0]), float(size_xy[1]), THICKNESS]),
                                mg.MeshLambertMaterial(color=GROUND_RGB))
    pose = np.eye(4)
    pose[:3, 3] = [float(center_xy[0]), float(center_xy[1]), height - BELOW - THICKNESS / 2]
    viewer["ground"].set_transform(pose)
