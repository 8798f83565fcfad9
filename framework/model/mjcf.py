"""The same robot in MuJoCo, for a side-by-side speed figure of one physics step.

:func:`mjcf` writes an MJCF model from the Pinocchio model of a :class:`Robot` (the planar
biped by default): one body per joint (a massless joint chain such as slide x -> slide z ->
hinge y of the torso is folded into the body of its first massive joint), the same
placements, masses, centres of mass and inertias, one motor per actuated joint, a small
contact sphere at each tip over a ground plane, MuJoCo's RK4 integrator at the same dt.
The contact is MuJoCo's own soft contact (default solref/solimp, mu = 0.8): the twin matches
the rigid-body dynamics exactly (see tests) but not the ground law, so compare its speed,
not its trajectories in contact. ``mujoco`` is imported lazily (extra ``bench``).

Only robots whose every joint is one coordinate (revolute or prismatic) have a twin; another
robot is a :class:`NoTwin` naming its joint.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from biped_adrc.core.errors import UserError
from biped_adrc.core.extras import require
from biped_adrc.model.robot import Robot

TIP_RADIUS = 0.005   # m; the plane sits one radius low so contact starts at tip height 0


class NoTwin(UserError):
    """A robot the MJCF writer cannot copy (a joint of more than one coordinate)."""


def _fmt(x) -> str:
    return " ".join(f"{float(v):.12g}" for v in np.ravel(x))


def mjcf(robot: Robot | None = None, dt: float = 0.005, friction: float = 0.8,
         ground_height: float = 0.0) -> str:
    """An MJCF string of ``robot`` (every joint one coordinate), MuJoCo joint order =
    Pinocchio joint order."""
    robot = robot or Robot.from_urdf("planar_biped.urdf")
    m, d = robot.model, robot.model.createData()
    for j in range(1, m.njoints):
        if m.joints[j].nv != 1:
            raise NoTwin(f"joint '{m.names[j]}' ({m.joints[j].shortname()}) has {m.joints[j].nv} coordinates; "
                         "the MuJoCo twin copies one-coordinate joints only")
    pin.computeJointJacobians(m, d, pin.neutral(m))
    children: dict[int, list[int]] = {j: [] for j in range(m.njoints)}
    for j in range(1, m.njoints):
        children[m.parents[j]].append(j)
    tips: dict[int, list[tuple[str, np.ndarray]]] = {}
    for name, f in zip(robot.tip_names, robot.tip_frames):
        frame = m.frames[f]
        tips.setdefault(frame.parentJoint, []).append((name, frame.placement.translation))
    actuated = {robot.names[i] for i in robot.joint_index} if len(robot.base_index) else set(robot.names)

    def joint_xml(j: int) -> str:
        S = pin.getJointJacobian(m, d, j, pin.LOCAL)[:, m.joints[j].idx_v]
        kind, axis = ("slide", S[:3]) if np.linalg.norm(S[:3]) > 0.5 else ("hinge", S[3:])
        return f'<joint name="{m.names[j]}" type="{kind}" axis="{_fmt(axis)}" limited="false" damping="0" armature="0"/>'

    def body_xml(j: int, indent: str) -> str:
        placement = m.jointPlacements[j]
        joints = [j]
        # fold a massless joint with one child at the same place into that child's body
        while m.inertias[joints[-1]].mass == 0.0 and len(children[joints[-1]]) == 1 \
                and m.jointPlacements[children[joints[-1]][0]].isIdentity() and joints[-1] not in tips:
            joints.append(children[joints[-1]][0])
        last = joints[-1]
        inertia = m.inertias[last]
        quat = pin.Quaternion(placement.rotation)
        lines = [f'{indent}<body name="{m.names[last]}_body" pos="{_fmt(placement.translation)}" '
                 f'quat="{quat.w:.12g} {quat.x:.12g} {quat.y:.12g} {quat.z:.12g}">']
        lines += [indent + "  " + joint_xml(k) for k in joints]
        if inertia.mass > 0:
            I = inertia.inertia
            lines.append(f'{indent}  <inertial pos="{_fmt(inertia.lever)}" mass="{inertia.mass:.12g}" '
                         f'fullinertia="{_fmt([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])}"/>')
        for name, pos in tips.get(last, []):
            lines.append(f'{indent}  <geom name="{name}" type="sphere" size="{TIP_RADIUS}" pos="{_fmt(pos)}" '
                         f'contype="1" conaffinity="1" friction="{friction} 0.005 0.0001"/>')
        for c in children[last]:
            lines.append(body_xml(c, indent + "  "))
        lines.append(f"{indent}</body>")
        return "\n".join(lines)

    bodies = "\n".join(body_xml(j, "    ") for j in children[0])
    motors = "\n".join(f'    <motor name="{n}" joint="{n}" gear="1"/>' for n in
                       (m.names[j] for j in range(1, m.njoints)) if n in actuated)
    return f"""<mujoco model="{m.name}_twin">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="{dt:.12g}" integrator="RK4" gravity="{_fmt(m.gravity.linear)}"/>
  <default><geom contype="0" conaffinity="0"/></default>
  <worldbody>
    <geom name="ground" type="plane" size="50 50 0.1" pos="0 0 {ground_height - TIP_RADIUS:.12g}"
          contype="1" conaffinity="1" friction="{friction} 0.005 0.0001"/>
{bodies}
  </worldbody>
  <actuator>
{motors}
  </actuator>
</mujoco>
"""


def load(robot: Robot | None = None, dt: float = 0.005):
    """(mujoco.MjModel, mujoco.MjData) of the twin."""
    mujoco = require("mujoco", "the MuJoCo twin")
    model = mujoco.MjModel.from_xml_string(mjcf(robot, dt))
    return model, mujoco.MjData(model)
