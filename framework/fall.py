"""When a simulated robot has fallen: the centre of mass of one of its links is below the
ground, which only its feet may touch (a contact model pushes on the tips alone, so a falling
torso or thigh would sink through the floor unopposed). A robot whose base is held (a
supported torso) cannot fall and is not watched.
"""

from __future__ import annotations

import pinocchio as pin

from .outcomes import PlantFell
from .robot import Robot


class FallWatch:
    def __init__(self, robot: Robot, ground_height: float = 0.0):
        # A copy of the model with a frame at each link's centre of mass: one kinematics call
        # then places them all (the cheapest of the ways to read them from Python).
        model = self.model = robot.model.copy()
        self.ground = float(ground_height)
        links = {f.parentJoint: f.name for f in model.frames
                 if f.type == pin.FrameType.BODY and f.placement.isIdentity()}   # the link, not a tip on it
        self.links, self.frames = [], []
        for j in range(1, model.njoints):
            inertia = model.inertias[j]
            if inertia.mass > 0:
                self.links.append(links.get(j, model.names[j]))
                placement = pin.SE3(pin.SE3.Identity().rotation, inertia.lever)
                self.frames.append(model.addFrame(pin.Frame(f"fall_watch_{j}", j, 0, placement, pin.FrameType.OP_FRAME)))
        self.data = model.createData()

    def check(self, q_pin, t: float) -> None:
        """Raise PlantFell when a link's centre of mass is below the ground at ``q_pin``."""
        pin.framesForwardKinematics(self.model, self.data, q_pin)
        oMf = self.data.oMf
        for k, f in enumerate(self.frames):
            z = oMf[f].translation[2]
            if z < self.ground:
                raise PlantFell(f"the simulated robot fell by t = {t:.3f} s: the centre of mass of "
                                f"'{self.links[k]}' is {self.ground - z:.3f} m below the ground")
