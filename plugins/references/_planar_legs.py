"""Base references (x0*, y0*, alpha*) of the planar biped from its leg kinematics (section 2).

With the conventions of urdf/planar_biped.urdf every link points "down" from its proximal
joint at an angle phi from the downward vertical, positive forward (+x):
torso (centre to hips) phi0 = -alpha, thigh phi1 = beta - alpha, shank phi2 = beta - gamma - alpha.
The tip of a leg then lies

    forward = sum_j l_j sin(phi_j)   ahead of the torso centre (x0),
    down    = sum_j l_j cos(phi_j)   below it (y0, the world z),

with l = (r0, l1, l2). Putting the lower tip on the ground (z = 0) gives
y0* = max over legs of down (= r0 cos(alpha*) + max[l1 cos + l2 cos]).
Time derivatives are exact (chain rule on phi, phi', phi''), so s(x*) of eq. (14) stays analytic.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from biped_adrc.api import ModelError
from biped_adrc.model.robot import Robot  # beyond the API: the nominal model's Pinocchio frames, for the legs' lengths

BASE = ("x0", "y0", "alpha")
LEG_JOINTS = (("beta_L", "gamma_L"), ("beta_R", "gamma_R"))


def chain_extent(lengths, phi, phi_d, phi_dd):
    """(forward, down) of a three-link planar chain and their first and second time
    derivatives (unrolled: it runs every control tick)."""
    l0, l1, l2 = lengths
    p0, p1, p2 = phi
    v0, v1, v2 = phi_d
    a0, a1, a2 = phi_dd
    s0, c0, s1, c1, s2, c2 = math.sin(p0), math.cos(p0), math.sin(p1), math.cos(p1), math.sin(p2), math.cos(p2)
    ls0, lc0, ls1, lc1, ls2, lc2 = l0 * s0, l0 * c0, l1 * s1, l1 * c1, l2 * s2, l2 * c2
    f = ls0 + ls1 + ls2
    d = lc0 + lc1 + lc2
    f_d = lc0 * v0 + lc1 * v1 + lc2 * v2
    d_d = -(ls0 * v0 + ls1 * v1 + ls2 * v2)
    f_dd = lc0 * a0 + lc1 * a1 + lc2 * a2 - (ls0 * v0 * v0 + ls1 * v1 * v1 + ls2 * v2 * v2)
    d_dd = -(ls0 * a0 + ls1 * a1 + ls2 * a2) - (lc0 * v0 * v0 + lc1 * v1 * v1 + lc2 * v2 * v2)
    return f, d, f_d, d_d, f_dd, d_dd


def smooth_max(a, b, a_d, b_d, a_dd, b_dd, width):
    """max(a, b) rounded within |a - b| < width, C2, with its first two time derivatives
    (element-wise on arrays).

    max = (a + b)/2 + |a - b|/2 with |x| replaced, for |x| < width, by the quartic
    width * (3/8 + 3/4 u^2 - 1/8 u^4), u = x/width, which meets |x| with equal value, slope
    and curvature at |u| = 1. It is >= max, by at most 3*width/16 (at a = b), and equal
    to max outside the band.
    """
    x, x_d, x_dd = a - b, a_d - b_d, a_dd - b_dd
    u = x / width
    u2 = u * u
    outside = np.abs(u) >= 1.0
    g = np.where(outside, np.abs(x), width * (0.375 + 0.75 * u2 - 0.125 * u2 * u2))
    g1 = np.where(outside, np.copysign(1.0, u), u * (1.5 - 0.5 * u2))
    g2 = np.where(outside, 0.0, 1.5 * (1.0 - u2) / width)
    return (0.5 * (a + b + g), 0.5 * (a_d + b_d + g1 * x_d),
            0.5 * (a_dd + b_dd + g2 * x_d * x_d + g1 * x_dd))


def max_share(a, b, a_d, b_d, width):
    """d smooth_max / d a, the share of ``a`` in the smooth max (that of b is one minus it),
    and its time derivative: 1 where a is the larger by more than ``width``, 0 where b is,
    a C1 blend between."""
    u = (a - b) / width
    inside = np.abs(u) < 1.0
    g1 = np.where(inside, u * (1.5 - 0.5 * u * u), np.copysign(1.0, u))
    g2 = np.where(inside, 1.5 * (1.0 - u * u) / width, 0.0)
    return 0.5 * (1.0 + g1), 0.5 * g2 * (a_d - b_d)


class PlanarLegs:
    """Link lengths and coordinate indices of the planar biped (read from its model)."""

    @staticmethod
    def applies(robot: Robot) -> bool:
        return {robot.names[i] for i in robot.base_index} == set(BASE)

    def __init__(self, robot: Robot):
        names = robot.names
        missing = [c for c in (*BASE, *LEG_JOINTS[0], *LEG_JOINTS[1]) if c not in names]
        if missing:
            raise ModelError(f"{robot.source}: base coordinates {', '.join(BASE)} need the leg "
                             f"joints of the planar biped; missing {', '.join(missing)}")
        # x0, y0, alpha: the base's forward, height and pitch coordinates
        self.forward_index, self.height_index, self.pitch_index = (names.index(c) for c in BASE)
        self.n = robot.n
        self.beta = tuple(names.index(h) for h, _ in LEG_JOINTS)
        self.gamma = tuple(names.index(k) for _, k in LEG_JOINTS)
        self.lengths = tuple(self._leg_lengths(robot, hip, knee) for hip, knee in LEG_JOINTS)

    @staticmethod
    def _leg_lengths(robot: Robot, hip: str, knee: str) -> tuple[float, float, float]:
        """(r0, l1, l2) from the joint and tip positions in the neutral configuration."""
        model, data = robot.model, robot.data
        pin.framesForwardKinematics(model, data, robot.to_pin(np.zeros(robot.n)))
        hip_id, knee_id = model.getJointId(hip), model.getJointId(knee)
        tips = [f for f in robot.tip_frames if model.frames[f].parentJoint == knee_id]
        if len(tips) != 1:
            raise ModelError(f"{robot.source}: expected one tip frame on joint {knee}, found {len(tips)}")
        points = [data.oMi[hip_id].translation, data.oMi[knee_id].translation,
                  data.oMf[tips[0]].translation]
        if any(abs(p[0]) > 1e-9 for p in points):
            raise ModelError(f"{robot.source}: the leg {hip}-{knee} is not straight below the torso "
                             "centre at q = 0; the planar base references need that layout")
        z = [0.0] + [float(p[2]) for p in points]
        return z[0] - z[1], z[1] - z[2], z[2] - z[3]

    def tip(self, leg: int, alpha, beta, gamma, beta_d, gamma_d, beta_dd, gamma_dd):
        """(down, down', down'', forward', forward'') of ``leg`` for a torso held at ``alpha``
        (alpha' = alpha'' = 0): the components of :meth:`extents`, operation for operation,
        with the torso link's rate terms (exact zeros) left out; the joint values may be
        arrays (one entry a time, Reference.sample)."""
        l0, l1, l2 = self.lengths[leg]
        p1 = beta - alpha
        p2 = beta - gamma - alpha
        v2 = beta_d - gamma_d
        a2 = beta_dd - gamma_dd
        ls1, lc1 = l1 * np.sin(p1), l1 * np.cos(p1)
        ls2, lc2 = l2 * np.sin(p2), l2 * np.cos(p2)
        return (l0 * math.cos(-alpha) + lc1 + lc2,
                -(ls1 * beta_d + ls2 * v2),
                -(ls1 * beta_dd + ls2 * a2) - (lc1 * beta_d * beta_d + lc2 * v2 * v2),
                lc1 * beta_d + lc2 * v2,
                lc1 * beta_dd + lc2 * a2 - (ls1 * beta_d * beta_d + ls2 * v2 * v2))

    def motion(self, qva: np.ndarray, alpha: float) -> tuple[tuple, tuple]:
        """For each leg (left, right): (down, down', down'', forward', forward'') of its tip
        relative to the torso centre held at pitch ``alpha``, a value per row of ``qva``
        ([q; v; a] a row per time); the interface gait shares with _floating_legs."""
        n, x = self.n, qva.T
        return tuple(self.tip(leg, alpha, x[b], x[g], x[n + b], x[n + g], x[2 * n + b], x[2 * n + g])
                     for leg, (b, g) in enumerate(zip(self.beta, self.gamma)))

    def extents(self, leg: int, alpha, beta, gamma, d1, d2):
        """Tip of ``leg`` (0 left, 1 right): forward, down and derivatives. ``d1``/``d2`` are
        the first/second derivatives of (alpha, beta, gamma)."""
        phi = (-alpha, beta - alpha, beta - gamma - alpha)
        phi_d = (-d1[0], d1[1] - d1[0], d1[1] - d1[2] - d1[0])
        phi_dd = (-d2[0], d2[1] - d2[0], d2[1] - d2[2] - d2[0])
        return chain_extent(self.lengths[leg], phi, phi_d, phi_dd)
