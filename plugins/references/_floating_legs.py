"""Base references of a two-legged robot on the virtual base (Robot.floating) from its leg
kinematics by Pinocchio: the 3-D counterpart of _planar_legs.py.

With the base at the origin, level but for ``torso_pitch`` (base_pitch*) and still, and the
joints at their references, forward kinematics with velocities and accelerations gives
each tip's position p, velocity p' and classical acceleration p''. Then, as on the planar
biped, base_z* puts the lower tip on the ground (down = -p_z through the smooth max) and
base_x* follows the stance tip (forward' = p'_x), base_y*, yaw* and roll* hold 0.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from biped_adrc.model.robot import VIRTUAL_BASE, Robot  # beyond the API: the virtual base and its tips' kinematics

NAMES = tuple(name for name, _ in VIRTUAL_BASE)


class FloatingLegs:
    """The tips' motion relative to the virtual base of a robot with two tips."""

    @staticmethod
    def applies(robot: Robot) -> bool:
        return tuple(robot.names[i] for i in robot.base_index) == NAMES and len(robot.tip_names) == 2

    def __init__(self, robot: Robot):
        self.robot, self.n = robot, robot.n
        self.model = robot.model
        self.data = self.model.createData()
        self.forward_index, self.height_index, self.pitch_index = (
            robot.names.index(c) for c in ("base_x", "base_z", "base_pitch"))
        self._base = np.asarray(robot.base_index)

    def motion(self, qva: np.ndarray, pitch: float) -> tuple[tuple, tuple]:
        """For each tip: (down, down', down'', forward', forward''), a value per row of
        ``qva`` ([q; v; a] a row per time), as PlanarLegs.motion."""
        n, model, data, robot = self.n, self.model, self.data, self.robot
        rows = np.array(qva[:, :3 * n], dtype=float).reshape(len(qva), 3, n)
        rows[:, :, self._base] = 0.0
        rows[:, 0, self.pitch_index] = pitch
        out = np.empty((len(qva), 2, 5))
        frame = pin.LOCAL_WORLD_ALIGNED
        for k, (q, v, a) in enumerate(rows):
            pin.forwardKinematics(model, data, robot.to_pin(q), robot.to_pin(v), robot.to_pin(a))
            for i, f in enumerate(robot.tip_frames):
                z = pin.updateFramePlacement(model, data, f).translation[2]
                vel = pin.getFrameVelocity(model, data, f, frame).linear
                acc = pin.getFrameClassicalAcceleration(model, data, f, frame).linear
                out[k, i] = (-z, -vel[2], -acc[2], vel[0], acc[0])
        return tuple(out[:, 0].T), tuple(out[:, 1].T)
