"""One robot drawn in one colour: Pinocchio's MeshcatVisualizer under ``runs/<name>``.

The colours are the palette's (biped_adrc.report.palette, the same as the report's figures): the
reference a translucent blue ghost, the runs red, green, ... Each robot sits in its own
lane, shifted along world y (the planar biped moves in the x-z plane), so the reference and
the compared runs stand side by side instead of on top of each other.

Node layout: ``runs/<name>`` carries the lane offset, ``runs/<name>/visuals/<geometry>``
the links (MeshcatVisualizer's own nodes; the shape itself is meshcat's ``<object>`` child,
so an animation bound to a link node survives the shape being reloaded).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from pinocchio.visualize import MeshcatVisualizer

from biped_adrc.report import palette

from .display_model import DisplayModel

REFERENCE_RGBA = (*palette.REFERENCE, palette.GHOST_OPACITY)
FAR_SIDE_SHADE = 0.6    # links on the +y side (the far leg seen from -y) are drawn darker
FRONT_SIDE = 0          # three.js FrontSide (meshcat's materials default to DoubleSide, 2)


def run_color(i: int) -> tuple[float, float, float, float]:
    return (*palette.run_color(i), 1.0)


class Ghost:
    """A robot under ``runs/<name>`` in colour ``rgba``, shifted by ``lane_y`` (m, world y)."""

    def __init__(self, viewer, model: DisplayModel, name: str, rgba, lane_y: float = 0.0):
        self.name = name
        self.model = model
        self.rgba = tuple(float(c) for c in rgba)
        self.lane_y = float(lane_y)
        self.root = f"runs/{name}"
        visual = model.visual.copy()
        far = _far_side(model)
        for g in visual.geometryObjects:
            shade = FAR_SIDE_SHADE if g.name in far else 1.0
            g.meshColor = np.array([*(shade * c for c in self.rgba[:3]), self.rgba[3]])
            g.overrideMaterial = False
        self.viz = MeshcatVisualizer(model.model, None, visual)
        self.viz.initViewer(viewer=_FrontFacesWhenTranslucent(viewer))
        self.viz.loadViewerModel(rootNodeName=self.root)
        self.viz.viewer = viewer
        self.offset = np.eye(4)
        self.offset[1, 3] = self.lane_y
        viewer[self.root].set_transform(self.offset)
        self._data = model.model.createData()
        self._geom_data = self.viz.visual_model.createData()

    def display(self, target, q_pin: np.ndarray) -> None:
        """Place the links at ``q_pin``: into ``target``, the live viewer or an animation frame."""
        own = self.viz.viewer
        self.viz.viewer = target
        try:
            self.viz.display(q_pin)
        finally:
            self.viz.viewer = own

    def world_points(self, q_pin: np.ndarray) -> np.ndarray:
        """The corners of every link's box (world, lane offset included): what the camera
        frames, the torso's top and the feet included."""
        visual = self.viz.visual_model
        pin.forwardKinematics(self.model.model, self._data, q_pin)
        pin.updateGeometryPlacements(self.model.model, self._data, visual, self._geom_data)
        pts = [self._data.oMi[j].translation for j in range(1, self.model.model.njoints)]
        for g, placement in zip(visual.geometryObjects, self._geom_data.oMg):   # a mesh comes scaled (meshScale)
            pts.extend(placement.act(corner) for corner in _box_corners(g.geometry))
        return np.array(pts) + np.array([0.0, self.lane_y, 0.0])

    def torso_position(self, q_pin: np.ndarray) -> np.ndarray:
        """The torso joint's position (world, lane offset included): what the camera follows."""
        pin.forwardKinematics(self.model.model, self._data, q_pin)
        return self._data.oMi[self.model.torso_joint].translation + np.array([0.0, self.lane_y, 0.0])

    def tip_positions(self, q_pin: np.ndarray) -> np.ndarray:
        """Tip positions (world, lane offset included), where the force arrows start."""
        return self.model.tip_positions(self._data, q_pin) + np.array([0.0, self.lane_y, 0.0])


def _far_side(model: DisplayModel) -> set[str]:
    """Geometries on the +y side of the robot's root at rest (the left leg of the planar biped)."""
    data = model.model.createData()
    geom_data = model.visual.createData()
    q = pin.neutral(model.model)
    pin.updateGeometryPlacements(model.model, data, model.visual, geom_data, q)
    return {g.name for g, M in zip(model.visual.geometryObjects, geom_data.oMg) if M.translation[1] > 1e-3}


def _box_corners(shape) -> list[np.ndarray]:
    """The eight corners of a shape's bounding box in its own frame."""
    shape.computeLocalAABB()
    lo, hi = np.asarray(shape.aabb_local.min_), np.asarray(shape.aabb_local.max_)
    return [np.where([i & 1, i & 2, i & 4], hi, lo) for i in range(8)]


class _FrontFacesWhenTranslucent:
    """The viewer as Pinocchio's loader sees it, with translucent links drawn front faces
    only: three.js draws a double-sided translucent mesh twice (back faces, then front), so
    an opacity of 0.45 would show as 1 - 0.55**2 = 0.70."""

    def __init__(self, viewer):
        self._viewer = viewer

    def __getitem__(self, path):
        return _FrontFacesNode(self._viewer[path])

    def __getattr__(self, name):
        return getattr(self._viewer, name)


class _FrontFacesNode:
    def __init__(self, node):
        self._node = node

    def set_object(self, geometry, material=None):
        if material is not None and getattr(material, "opacity", 1.0) < 1.0:
            material.side = FRONT_SIDE
        return self._node.set_object(geometry, material)

    def __getattr__(self, name):
        return getattr(self._node, name)
