"""When a simulated robot has fallen. Only the feet may touch the ground (a contact model
pushes on the tips alone, so a falling torso or thigh would sink through the floor
unopposed), so the run has fallen when, at a check:

- the centre of mass of one of its links is below the ground;
- a joint origin other than the base's (the planar biped's hips and knees) is below the
  ground -- a joint at which a tip sits is a foot and is not watched;
- with ``[fall] torso_min_height``, the torso's centre of mass (the link the base carries)
  is less than that height above the ground.

The checks are made in that order and the first that trips names itself in the PlantFell
message (the link, the joint, or the torso's height). A robot whose base is held (a
supported torso) cannot fall and is not watched.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..core.outcomes import PlantFell
from .robot import Robot


@dataclass(frozen=True)
class FallParams:
    """``[fall]``: when a simulated free robot has fallen, besides the rules that always hold (a
    link's centre of mass, or a joint other than the base's and the feet's, below the ground)."""

    torso_min_height: float | None = field(default=None, metadata={
        "help": "the run has fallen when the torso's centre of mass is less than this above the ground; "
                "none = no such rule",
        "unit": "m"})

    def validate(self) -> None:
        h = self.torso_min_height
        if h is not None and not (math.isfinite(h) and h > 0):
            raise ValueError(f"key 'torso_min_height' must be a positive number of metres above the ground, got {h!r}")


class FallWatch:
    def __init__(self, robot: Robot, ground_height: float = 0.0, torso_min_height: float | None = None):
        # A copy of the model with a frame at each link's centre of mass: one kinematics call
        # then places them all, and the joint origins with them (the cheapest of the ways to
        # read them from Python).
        model = self.model = robot.model.copy()
        self.ground = float(ground_height)
        self.torso_min_height = None if torso_min_height is None else float(torso_min_height)
        links = {f.parentJoint: f.name for f in model.frames
                 if f.type == pin.FrameType.BODY and f.placement.isIdentity()}   # the link, not a tip on it
        self.links, self.frames = [], []
        com_frame = {}
        for j in range(1, model.njoints):
            inertia = model.inertias[j]
            if inertia.mass > 0:
                self.links.append(links.get(j, model.names[j]))
                placement = pin.SE3(pin.SE3.Identity().rotation, inertia.lever)
                com_frame[j] = model.addFrame(pin.Frame(f"fall_watch_{j}", j, 0, placement, pin.FrameType.OP_FRAME))
                self.frames.append(com_frame[j])
        # The joints other than the base's, less those a tip sits on (a foot).
        base = {model.getJointId(name) for name in robot.description.base if model.existJointName(name)}
        feet = {model.frames[f].parentJoint for f in robot.tip_frames
                if np.allclose(model.frames[f].placement.translation, 0.0)}
        self.joints = [j for j in range(1, model.njoints) if j not in base and j not in feet]
        # The torso: the link carried by the last joint of the base chain.
        torso = max(base) if base else None
        self.torso_link = links.get(torso, model.names[torso]) if torso is not None else None
        if torso is not None and torso not in com_frame:
            com_frame[torso] = model.addFrame(pin.Frame(f"fall_watch_{torso}", torso, 0, pin.SE3.Identity(),
                                                        pin.FrameType.OP_FRAME))
        self.torso_frame = com_frame.get(torso)
        self.data = model.createData()

        def placed(f):
            return model.frames[f].parentJoint, model.frames[f].placement.translation

        # The watched points in the order the rules read them -- each link's centre of mass, each
        # joint, the torso's centre of mass -- as (joint, offset in the joint's frame): what a
        # compiled step that has the joints' placements needs to give their heights (points_z).
        points = [placed(f) for f in self.frames] + [(j, np.zeros(3)) for j in self.joints]
        if self.torso_frame is not None:
            points.append(placed(self.torso_frame))
        self.point_joints = np.array([j for j, _ in points], dtype=np.intc)
        self.point_offsets = np.array([offset for _, offset in points], dtype=float).reshape(-1, 3)

    def points_z(self, q_pin) -> list[float]:
        """World heights of the watched points (see point_joints) at ``q_pin``."""
        pin.framesForwardKinematics(self.model, self.data, q_pin)
        oMf, oMi = self.data.oMf, self.data.oMi
        z = [oMf[f].translation[2] for f in self.frames] + [oMi[j].translation[2] for j in self.joints]
        if self.torso_frame is not None:
            z.append(oMf[self.torso_frame].translation[2])
        return z

    def check(self, q_pin, t: float) -> None:
        """Raise PlantFell when a rule of the module's docstring trips at ``q_pin``."""
        self.judge(self.points_z(q_pin), t)

    def judge(self, z: list[float], t: float) -> None:
        """Raise PlantFell when a rule trips for the watched points' heights ``z`` (points_z's)."""
        links = len(self.frames)
        for k in range(links):
            if z[k] < self.ground:
                raise PlantFell(f"the simulated robot fell by t = {t:.3f} s: the centre of mass of "
                                f"'{self.links[k]}' is {self.ground - z[k]:.3f} m below the ground")
        for k, j in enumerate(self.joints, links):
            if z[k] < self.ground:
                raise PlantFell(f"the simulated robot fell by t = {t:.3f} s: joint '{self.model.names[j]}' "
                                f"is {self.ground - z[k]:.3f} m below the ground, which only the feet may touch")
        limit = self.torso_min_height
        if limit is not None and self.torso_frame is not None:
            height = z[-1] - self.ground
            if height < limit:
                raise PlantFell(f"the simulated robot fell by t = {t:.3f} s: the centre of mass of the torso "
                                f"'{self.torso_link}' is {height:.3f} m above the ground, below "
                                f"[fall] torso_min_height = {limit:g} m")
