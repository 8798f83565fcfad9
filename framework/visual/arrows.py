"""Contact forces as arrows: one per tip, from the tip along the ground's force on the robot
(the F in tau = J^T F that the contact model adds to eq. 1), its length proportional to |F|.

Node layout under ``forces/<run>/<tip>``: the arrow node carries position, direction
(its local +y along F) and visibility; ``len`` is scaled along y to the arrow's length and
holds the shaft, a unit cylinder from y = 0 to 1; ``head`` is moved to the end and holds the
cone. The shapes never change, only the three nodes' transforms, so one animation track
per node replays the forces.
"""

from __future__ import annotations

import meshcat.geometry as mg
import numpy as np
import pinocchio as pin

MIN_FORCE = 0.5            # N: a tip carrying less (in the air) shows no arrow
SHAFT_RADIUS = 0.014       # m
HEAD_LENGTH = 0.07         # m
HEAD_RADIUS = 0.035        # m
ARROW_RGBA = (0.12, 0.12, 0.12, 1.0)   # near-black: apart from every robot colour
Y_AXIS = np.array([0.0, 1.0, 0.0])


class ForceArrow:
    def __init__(self, viewer, path: str, rgba=ARROW_RGBA):
        self.path = path
        material = mg.MeshLambertMaterial(color=_hex(rgba), opacity=float(rgba[3]), transparent=rgba[3] < 1)
        shaft = np.eye(4)
        shaft[1, 3] = 0.5
        viewer[f"{path}/len/shaft"].set_object(mg.Cylinder(1.0, SHAFT_RADIUS), material)
        viewer[f"{path}/len/shaft"].set_transform(shaft)
        cone = np.eye(4)
        cone[1, 3] = HEAD_LENGTH / 2
        viewer[f"{path}/head/cone"].set_object(
            mg.Cylinder(HEAD_LENGTH, radiusTop=0.0, radiusBottom=HEAD_RADIUS), material)
        viewer[f"{path}/head/cone"].set_transform(cone)

    def show(self, target, origin: np.ndarray, force: np.ndarray, scale: float, animated: bool = False) -> None:
        """Point the arrow from ``origin`` along ``force`` (N; scale: m per N).

        ``target`` is the live viewer or an animation frame (``animated``: its set_property
        takes a type)."""
        f = np.asarray(force, dtype=float)
        magnitude = float(np.linalg.norm(f)) if np.all(np.isfinite(f)) else 0.0
        visible = magnitude >= MIN_FORCE
        pose = np.eye(4)
        pose[:3, 3] = origin
        if visible:
            pose[:3, :3] = pin.Quaternion.FromTwoVectors(Y_AXIS, f / magnitude).toRotationMatrix()
        length = max(magnitude * scale - HEAD_LENGTH, 1e-3) if visible else 1e-3
        stretch = np.diag([1.0, length, 1.0, 1.0])
        head = np.eye(4)
        head[1, 3] = length
        node = target[self.path]
        node.set_transform(pose)
        if animated:
            node.set_property("visible", "boolean", visible)
        else:
            node.set_property("visible", visible)
        target[f"{self.path}/head"].set_transform(head)
        if animated:      # an animation track keys position and quaternion only: scale separately
            target[f"{self.path}/len"].set_property("scale", "vector3", [1.0, length, 1.0])
        else:
            target[f"{self.path}/len"].set_transform(stretch)


def _hex(rgba) -> int:
    r, g, b = (int(round(255 * float(c))) for c in rgba[:3])
    return (r << 16) | (g << 8) | b
