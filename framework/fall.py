"""When a simulated robot has fallen: the centre of mass of one of its links is below the
ground, which only its feet may touch (a contact model pushes on the tips alone, so a falling
torso or thigh would sink through the floor unopposed). A robot whose base is held (a
supported torso) cannot fall and is not watched.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .outcomes import PlantFell
from .robot import Robot


class FallWatch:
    def __init__(self, robot: Robot, ground_height: float = 0.0):
        model = self.model = robot.model
        self.data = model.createData()          # its own: the plant's is the contact model's
        self.ground = float(ground_height)
        self.joints = [j for j in range(1, model.njoints) if model.inertias[j].mass > 0]
        self.levers = np.array([model.inertias[j].lever for j in self.joints])
        links = {f.parentJoint: f.name for f in model.frames
                 if f.type == pin.FrameType.BODY and f.placement.isIdentity()}   # the link, not a tip on it
        self.links = [links.get(j, model.names[j]) for j in self.joints]

    def check(self, q_pin: np.ndarray, t: float) -> None:
        """Raise PlantFell when a link's centre of mass is below the ground at ``q_pin``."""
        pin.forwardKinematics(self.model, self.data, q_pin)
        oMi = self.data.oMi
        for k, j in enumerate(self.joints):
            placement = oMi[j]
            z = placement.translation[2] + placement.rotation[2] @ self.levers[k]
            if z < self.ground:
                raise PlantFell(f"the simulated robot fell by t = {t:.3f} s: the centre of mass of "
                                f"'{self.links[k]}' is {self.ground - z:.3f} m below the ground")
