"""The periodic orbit of a hybrid-invariant gait, from its zero dynamics in closed form.

On the constraint surface theta'' = a(theta) + b(theta) theta'^2 (stance.py), so zeta =
theta'^2 / 2 obeys the linear equation d zeta / d theta = a + 2 b zeta: over one step
zeta- = phi zeta+ + psi. The impact multiplies the phase rate by delta (theta'+ = delta
theta'-), so the restricted Poincare map is zeta+ -> delta^2 (phi zeta+ + psi), with the
fixed point zeta* = delta^2 psi / (1 - delta^2 phi), exponentially stable when its slope
delta^2 phi < 1 (Westervelt, Grizzle & Koditschek 2003, Theorem 3). The step time is the
integral of d theta / theta'.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .gait import Gait
from .stance import PinnedStance

NODES = 40           # grid intervals over a step (RK4 on nodes and midpoints)


@dataclass
class OrbitSolution:
    theta: np.ndarray          # (N + 1,) phase nodes, theta+ .. theta-
    q: np.ndarray              # (N + 1, n) configuration (stance foot at the origin)
    dq: np.ndarray             # (N + 1, n) dq / dtheta
    zeta: np.ndarray           # (N + 1,) theta'^2 / 2 on the orbit
    u: np.ndarray              # (N + 1, 4) joint torques, output order
    force: np.ndarray          # (N + 1, 2) the stance foot's (F_x, F_z)
    swing: np.ndarray          # (N + 1, 2) the swing foot's (x, z) from the stance foot
    impulse: np.ndarray        # (2,) touchdown impulse on the new stance foot
    release_vz: float          # the old stance foot's vertical velocity after touchdown
    delta: float               # theta'+ / theta'-
    slope: float               # delta^2 phi: the restricted Poincare map's slope
    step_time: float           # s (nan when the orbit does not exist)
    work: float                # integral of sum |u_j q_j'| dt over a step, J

    @property
    def exists(self) -> bool:
        return bool(np.all(self.zeta > 0) and math.isfinite(self.step_time))

    @property
    def theta_dot(self) -> np.ndarray:
        return np.sqrt(np.maximum(2.0 * self.zeta, 0.0))

    @property
    def step_length(self) -> float:
        return float(self.swing[-1, 0])


def periodic_orbit(model: PinnedStance, gait: Gait, nodes: int = NODES) -> OrbitSolution:
    thetas = np.linspace(gait.theta_plus, gait.theta_minus, 2 * nodes + 1)
    a, b = np.empty(len(thetas)), np.empty(len(thetas))
    at_nodes = []
    for i, th in enumerate(thetas):
        q, dq, ddq = model.on_gait(gait, th)
        z0, z1 = model.zero_dynamics(q, dq, ddq)
        a[i], b[i] = z0[0], z1[0]
        if i % 2 == 0:
            at_nodes.append((q, dq, z0, z1))
    # d(phi, psi)/dtheta = (2 b phi, a + 2 b psi), phi(theta+) = 1, psi(theta+) = 0
    step = thetas[2] - thetas[0]
    phi, psi = np.ones(nodes + 1), np.zeros(nodes + 1)
    for i in range(nodes):
        j = 2 * i
        def f(k, y):
            return np.array([2 * b[k] * y[0], a[k] + 2 * b[k] * y[1]])
        y = np.array([phi[i], psi[i]])
        k1 = f(j, y)
        k2 = f(j + 1, y + 0.5 * step * k1)
        k3 = f(j + 1, y + 0.5 * step * k2)
        k4 = f(j + 2, y + step * k3)
        phi[i + 1], psi[i + 1] = y + step / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    q_minus, dq_minus = at_nodes[-1][0], at_nodes[-1][1]
    v_plus, impulse, release_vz = model.impact(q_minus, dq_minus, 1)
    delta = float(model.vc.c[0] @ model.vc.relabel(v_plus))
    slope = delta * delta * phi[-1]
    zeta_plus = delta * delta * psi[-1] / (1.0 - slope) if slope < 1.0 else math.nan
    zeta = phi * zeta_plus + psi
    q = np.array([x[0] for x in at_nodes])
    dq = np.array([x[1] for x in at_nodes])
    u = np.array([x[2][1:5] + 2 * z * x[3][1:5] for x, z in zip(at_nodes, zeta)])
    force = np.array([x[2][5:] + 2 * z * x[3][5:] for x, z in zip(at_nodes, zeta)])
    tips = np.array([model.robot.tip_positions(qi) for qi in q])
    st, sw = model.tip(0), model.tip(1)
    swing = tips[:, sw][:, [0, 2]] - tips[:, st][:, [0, 2]]
    theta_nodes = thetas[::2]
    if np.all(zeta > 0):
        step_time = float(trapezoid(1.0 / np.sqrt(2.0 * zeta), theta_nodes))
    else:
        step_time = math.nan
    power = np.abs(u * dq[:, model.vc.outputs[0]]).sum(axis=1)      # per unit theta
    work = float(trapezoid(power, theta_nodes))
    theta_dot_minus = math.sqrt(max(2.0 * zeta[-1], 0.0))
    return OrbitSolution(theta_nodes, q, dq, zeta, u, force, swing, impulse * theta_dot_minus, release_vz * theta_dot_minus,
                         delta, slope, step_time, work)


def trapezoid(y: np.ndarray, x: np.ndarray) -> float:
    """The trapezoid rule's integral of samples y at x."""
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))


class OrbitInTime:
    """The orbit as a walk in time: step j is the solution's step with the legs' roles
    swapped j times and the robot a step length further on (the designed gait's motion)."""

    def __init__(self, sol: OrbitSolution, relabel, forward: int):
        """``relabel``: the legs' swap of a state (VirtualConstraints.relabel); ``forward``: the
        index of the torso's forward coordinate (x0)."""
        rate = sol.theta_dot
        self.step_time = sol.step_time
        self.times = np.concatenate([[0.0], np.cumsum(0.5 * (1 / rate[1:] + 1 / rate[:-1]) * np.diff(sol.theta))])
        self.q, self.v = sol.q, sol.dq * rate[:, None]
        self.step_length = sol.step_length
        self.relabel = relabel
        self.forward = forward

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        j, tau = divmod(max(t, 0.0), self.step_time)
        q = np.array([np.interp(tau, self.times, self.q[:, i]) for i in range(self.q.shape[1])])
        v = np.array([np.interp(tau, self.times, self.v[:, i]) for i in range(self.v.shape[1])])
        if int(j) % 2:
            q, v = self.relabel(q), self.relabel(v)
        q[self.forward] += j * self.step_length
        return q, v
