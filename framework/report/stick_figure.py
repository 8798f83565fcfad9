"""Stick-figure postures of a run's robot (the paper's Fig. 5), by Pinocchio forward kinematics.

The figure is drawn from the robot of the run's scenario, not from hand-coded link lengths:
every joint origin is joined to its parent's (hips to the torso, knees to the hips, ...), the
contact frames (leg tips, soles) to the joint that carries them, and a link that branches
(the torso) is drawn along its visual box's long axis, which gives the torso top. The plane
of the drawing is the sagittal x-z plane (the paper's X, Y).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from ..core.errors import ConfigError
from ..model.robot import DEFAULT_URDF, Robot, resolve_urdf, scenario_robot
from ..run.scenario import Scenario, initial_state


class StickFigure:
    """Segments (k, 2, 2) in the x-z plane of the robot at configuration q (declared order)."""

    def __init__(self, robot: Robot, urdf_path: Path | None = None):
        self.robot = robot
        model = robot.model
        self._data = model.createData()
        children: dict[int, list[int]] = {}
        for j in range(1, model.njoints):
            children.setdefault(model.parents[j], []).append(j)
        # Joint-to-joint segments, skipping the virtual base chain (world -> x0 -> y0 -> alpha):
        # a segment starts at a joint that rotates, or ends in a joint offset from its parent.
        self._joint_pairs = [(model.parents[j], j) for j in range(1, model.njoints)
                             if model.parents[j] > 0 and _moves_a_body(model, model.parents[j])]
        self._tip_pairs = [(model.frames[f].parentJoint, f) for f in robot.tip_frames]
        self._axes = []                   # (joint, placement of the box in it, half length along its long axis)
        if urdf_path is not None:
            for joint, placement, axis in _branching_boxes(model, urdf_path, children):
                self._axes.append((joint, placement, axis))

    def segments(self, q: np.ndarray) -> np.ndarray:
        model, data = self.robot.model, self._data
        pin.framesForwardKinematics(model, data, self.robot.to_pin(np.asarray(q, dtype=float)))
        segs = [(data.oMi[a].translation, data.oMi[b].translation) for a, b in self._joint_pairs]
        segs += [(data.oMi[j].translation, data.oMf[f].translation) for j, f in self._tip_pairs]
        for joint, placement, axis in self._axes:
            world = data.oMi[joint] * placement
            segs.append((world.act(axis), world.act(-axis)))
        return np.array([[(a[0], a[2]), (b[0], b[2])] for a, b in segs], dtype=float)


def _moves_a_body(model: pin.Model, j: int) -> bool:
    """False for the prismatic joints of a virtual planar base (they carry no link of their own)."""
    return "P" not in model.joints[j].shortname().replace("JointModel", "")


def _branching_boxes(model: pin.Model, urdf_path: Path, children: dict[int, list[int]]):
    """The long axis of each box visual of a link that carries two or more joints (the torso)."""
    try:
        geom = pin.buildGeomFromUrdf(model, str(urdf_path), pin.VISUAL)
    except Exception:  # meshes that cannot be found: the joint-to-joint segments remain
        return []
    out = []
    for obj in geom.geometryObjects:
        half = getattr(obj.geometry, "halfSide", None)
        if half is None or len(children.get(obj.parentJoint, [])) < 2:
            continue
        axis = np.zeros(3)
        k = int(np.argmax([half[0], half[2]])) * 2       # the longer of x and z: the drawing plane
        axis[k] = half[k]
        out.append((obj.parentJoint, obj.placement, axis))
    return out


def figure_of_run(meta: dict) -> tuple[StickFigure, np.ndarray, list[int]]:
    """The stick figure of the robot in a run's scenario, the full configuration to fill
    (the locked base of a supported torso at its initial state) and, for each logged
    coordinate, its index in that configuration."""
    config = meta.get("scenario")
    if not isinstance(config, dict):
        raise ConfigError("the run carries no scenario; the posture figure needs its robot", "meta.scenario")
    source = str(meta.get("scenario_source", ""))
    base_dir = Path(source).resolve().parent if source and Path(source).is_file() else None
    spec = config.get("robot", {}).get("urdf", DEFAULT_URDF)
    robot = scenario_robot(config.get("robot", {}), base_dir)
    q_full, _ = initial_state(Scenario(config, source or "run", base_dir), robot)
    names = list(meta["coordinates"])
    missing = [c for c in names if c not in robot.names]
    if missing:
        raise ConfigError(f"coordinates {missing} are not in the robot {spec}", "meta.coordinates")
    return StickFigure(robot, resolve_urdf(spec, base_dir)), q_full, [robot.names.index(c) for c in names]


def tips_of_run(meta: dict):
    """The tips' world positions (k, 3) of a logged configuration (the run's coordinates),
    by the run's robot; None when the run carries no robot to read it against."""
    try:
        figure, q_full, index = figure_of_run(meta)
    except ConfigError:
        return None
    robot = figure.robot

    def tips(q: np.ndarray) -> np.ndarray:
        q_full[index] = q
        return robot.tip_positions(q_full)
    return tips


def ground_height(meta: dict) -> float | None:
    contact = (meta.get("scenario") or {}).get("contact", {})
    if contact.get("model", "compliant") == "none":
        return None
    return float(contact.get("ground_height", 0.0))
