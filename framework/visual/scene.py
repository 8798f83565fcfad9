"""One robot drawn in one colour: Pinocchio's MeshcatVisualizer under ``runs/<name>``.

The paper's Fig. 5 draws the reference in blue, the GPI-observer run in red and the
super-twisting run in green; the colours below follow it. Each robot sits in its own lane,
shifted along world y (the planar biped moves in the x-z plane), so the reference and the
compared runs stand side by side instead of on top of each other.

Node layout: ``runs/<name>`` carries the lane offset, ``runs/<name>/visuals/<geometry>``
the links (MeshcatVisualizer's own nodes; the shape itself is meshcat's ``<object>`` child,
so an animation bound to a link node survives the shape being reloaded).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from pinocchio.visualize import MeshcatVisualizer

from .display_model import DisplayModel

REFERENCE_RGBA = (0.15, 0.35, 0.95, 0.55)     # blue, translucent: a ghost
RUN_RGBA = ((0.90, 0.10, 0.10, 1.0),          # red   (GPI in Fig. 5)
            (0.10, 0.70, 0.15, 1.0),          # green (ST in Fig. 5)
            (0.95, 0.55, 0.05, 1.0),          # orange
            (0.55, 0.20, 0.80, 1.0),          # purple
            (0.05, 0.65, 0.70, 1.0))          # teal
RUN_COLOR_NAMES = ("red", "green", "orange", "purple", "teal")
FAR_SIDE_SHADE = 0.6    # links on the +y side (the far leg seen from -y) are drawn darker


def run_color(i: int) -> tuple[float, float, float, float]:
    return RUN_RGBA[i % len(RUN_RGBA)]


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
        self.viz.initViewer(viewer=viewer)
        self.viz.loadViewerModel(rootNodeName=self.root)
        self.offset = np.eye(4)
        self.offset[1, 3] = self.lane_y
        viewer[self.root].set_transform(self.offset)
        self._data = model.model.createData()

    def display(self, target, q_pin: np.ndarray) -> None:
        """Place the links at ``q_pin``: into ``target``, the live viewer or an animation frame."""
        own = self.viz.viewer
        self.viz.viewer = target
        try:
            self.viz.display(q_pin)
        finally:
            self.viz.viewer = own

    def world_points(self, q_pin: np.ndarray) -> np.ndarray:
        """Link positions (world, lane offset included): what the camera frames."""
        pin.forwardKinematics(self.model.model, self._data, q_pin)
        pts = np.array([self._data.oMi[j].translation for j in range(1, self.model.model.njoints)])
        return pts + np.array([0.0, self.lane_y, 0.0])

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
