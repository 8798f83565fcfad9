"""The planar biped in single support: its stance foot pinned to the ground (a point foot,
no slip), every quantity from Pinocchio's algorithms in the declared coordinates.

- ``on_gait``: the configuration the virtual constraints give at a phase theta, with its
  theta-derivatives (the stance foot held at the origin by the base coordinates);
- ``zero_dynamics``: eq. (1) with the stance foot's force lambda, M q'' + b = S u + J^T lambda,
  solved on the constraint surface: q'' = q_theta theta'' + q_theta_theta theta'^2 makes
  theta'', u and lambda affine in theta'^2 (Westervelt et al. 2003, the hybrid zero dynamics);
- ``impact``: the swing foot's plastic touchdown by Pinocchio's impulse dynamics, the
  old stance foot released (it must then move up);
- ``pinned``: q'' = a(q, q') + B(q) u in single support, the model of the classic HZD law.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..model.robot import Robot
from .gait import Gait, VirtualConstraints

PLANAR = [0, 2]      # the world x and z rows of a tip's Jacobian
LWA = pin.LOCAL_WORLD_ALIGNED


class PinnedStance:
    def __init__(self, robot: Robot, constraints: VirtualConstraints):
        self.robot = robot
        self.vc = constraints
        names = robot.names
        self.base = np.array([names.index("x0"), names.index("y0")])
        self.angles = np.array([i for i in range(robot.n) if i not in self.base])
        self.n = robot.n
        self._S = [np.eye(self.n)[:, out] for out in constraints.outputs]
        model = robot.model
        self._impacts = []
        for f in robot.tip_frames:
            frame = model.frames[f]
            c = pin.RigidConstraintModel(pin.ContactType.CONTACT_3D, model, frame.parentJoint, frame.placement,
                                         0, pin.SE3.Identity(), LWA)
            cms = pin.StdVec_RigidConstraintModel()
            cms.append(c)
            cds = pin.StdVec_RigidConstraintData()
            cds.append(c.createData())
            self._impacts.append((cms, cds))
        self._data = model.createData()
        self._prox = pin.ProximalSettings(1e-12, 1e-10, 50)

    def tip(self, stance: int) -> int:
        return self.vc.tips[stance]

    def on_gait(self, gait: Gait, theta: float, stance: int = 0, foot_x: float = 0.0):
        """(q, q_theta, q_theta_theta) on the gait at phase ``theta``, stance foot at (foot_x, 0)."""
        vc, robot = self.vc, self.robot
        out, c = vc.outputs[stance], vc.c[stance]
        hd, dhd, ddhd = gait.desired(theta)
        ct = c[vc.torso]
        q, dq, ddq = np.zeros(self.n), np.zeros(self.n), np.zeros(self.n)
        q[out], dq[out], ddq[out] = hd, dhd, ddhd
        q[vc.torso] = (theta - c[out] @ hd) / ct
        dq[vc.torso] = (1.0 - c[out] @ dhd) / ct
        ddq[vc.torso] = -(c[out] @ ddhd) / ct
        J = self._place_base(q, stance, foot_x)
        dq[self.base] = -J @ dq[self.angles]
        ddq[self.base] = -(J @ ddq[self.angles] + robot.tip_bias_accelerations(q, dq)[self.tip(stance), PLANAR])
        return q, dq, ddq

    def hold_foot(self, q, v, stance: int = 0, foot_x: float = 0.0):
        """(q, v) with the base coordinates moved so that the stance tip is at (foot_x, 0), still."""
        q, v = np.array(q, dtype=float), np.array(v, dtype=float)
        v[self.base] = -self._place_base(q, stance, foot_x) @ v[self.angles]
        return q, v

    def _place_base(self, q, stance: int, foot_x: float) -> np.ndarray:
        """Move q's base (in place) to put the stance tip at (foot_x, 0); the tip's planar
        Jacobian on the other coordinates (its base columns are the identity)."""
        pos, _, jac = self.robot.tip_kinematics(q)
        k = self.tip(stance)
        q[self.base] += np.array([foot_x, 0.0]) - pos[k, PLANAR]
        return jac[k][PLANAR][:, self.angles]

    def zero_dynamics(self, q, dq, ddq, stance: int = 0):
        """(z0, z1): [theta'', u (output order), lambda_x, lambda_z] = z0 + theta'^2 z1."""
        robot = self.robot
        M = robot.mass_matrix(q)
        g = robot.gravity_forces(q)
        coriolis = robot.bias(q, dq) - g                       # C(q, q_theta) q_theta
        J = robot.tip_kinematics(q)[2][self.tip(stance)][PLANAR]
        A = np.column_stack([M @ dq, -self._S[stance], -J.T])
        z = np.linalg.solve(A, np.column_stack([-g, -(M @ ddq + coriolis)]))
        return z[:, 0], z[:, 1]

    def impact(self, q, v, new_stance: int):
        """(v+, impulse (x, z), the released foot's vertical velocity after) of the touchdown of
        tip ``new_stance``'s leg: Pinocchio's impulse dynamics, plastic (restitution 0)."""
        robot = self.robot
        cms, cds = self._impacts[self.tip(new_stance)]
        pin.initConstraintDynamics(robot.model, self._data, cms, cds)
        v_plus = robot.from_pin(pin.impulseDynamics(robot.model, self._data, robot.to_pin(q), robot.to_pin(v),
                                                    cms, cds, 0.0, self._prox).copy())
        impulse = np.array(cds[0].contact_force.linear)[PLANAR]
        _, vel, _ = robot.tip_kinematics(q, v_plus)
        return v_plus, impulse, float(vel[self.tip(1 - new_stance), 2])

    def pinned(self, q, v, stance: int):
        """(a, B): q'' = a + B u with the stance tip held (u in output order)."""
        robot = self.robot
        M = robot.mass_matrix(q)
        b = robot.bias(q, v)
        k = self.tip(stance)
        J = robot.tip_kinematics(q)[2][k][PLANAR]
        Jdv = robot.tip_bias_accelerations(q, v)[k, PLANAR]
        K = np.zeros((self.n + 2, self.n + 2))
        K[:self.n, :self.n], K[:self.n, self.n:], K[self.n:, :self.n] = M, -J.T, J
        rhs = np.zeros((self.n + 2, 5))
        rhs[:self.n, 0], rhs[self.n:, 0] = -b, -Jdv
        rhs[:self.n, 1:] = self._S[stance]
        x = np.linalg.solve(K, rhs)[:self.n]
        return x[:, 0], x[:, 1:]
