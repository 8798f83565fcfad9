"""Pushes on the simulated robot: ``[[push]]``, each a force held on a named link for a while.

    [[push]]
    link = "torso"            # a link of the plant's URDF
    t = 1.0                   # s, when it starts
    duration = 0.1            # s
    force = [40.0, 0.0, 0.0]  # N, world frame, at the link's centre of mass

The force enters the plant's dynamics as the generalised force J(q)^T F of the point it acts
on (J: the point's linear Jacobian), evaluated at the start of each control period and held
over it, and scaled by the share of the period the push covers. It is ground truth: the
observer learns of it only through the measurements, as the lumped disturbance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..core.errors import ConfigError
from .robot import Robot


@dataclass(frozen=True)
class Push:
    link: str
    t: float
    duration: float
    force: tuple[float, float, float]

    @property
    def end(self) -> float:
        return self.t + self.duration


def pushes_from(table, robot: Robot, where: str) -> list[Push]:
    """The ``[[push]]`` array of a scenario, checked against the plant's links."""
    if table is None:
        return []
    if isinstance(table, dict):
        table = [table]
    if not isinstance(table, list):
        raise ConfigError("must be an array of tables ([[push]])", where)
    bodies = {f.name for f in robot.model.frames if f.type == pin.FrameType.BODY and f.parentJoint > 0}
    out = []
    for i, row in enumerate(table):
        at = f"{where}[{i}]"
        if not isinstance(row, dict):
            raise ConfigError("must be a table with link, t, duration, force", at)
        unknown = sorted(set(row) - {"link", "t", "duration", "force"})
        if unknown:
            raise ConfigError("unknown key; allowed: duration, force, link, t", f"{at} {unknown[0]}")
        link = row.get("link")
        if link not in bodies:
            raise ConfigError(f"{link!r} is not a link of the plant; links: {', '.join(sorted(bodies))}", f"{at} link")
        t, duration = row.get("t"), row.get("duration")
        for key, value in (("t", t), ("duration", duration)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise ConfigError(f"must be a number of seconds >= 0, got {value!r}", f"{at} {key}")
        force = row.get("force")
        if (not isinstance(force, list) or len(force) != 3
                or not all(isinstance(f, (int, float)) and not isinstance(f, bool) and math.isfinite(f) for f in force)):
            raise ConfigError(f"needs 3 numbers [fx, fy, fz] (N, world frame), got {force!r}", f"{at} force")
        out.append(Push(link, float(t), float(duration), tuple(float(f) for f in force)))
    return out


class PushForces:
    """The generalised forces of a plant's pushes, Pinocchio's joint order."""

    def __init__(self, robot: Robot, pushes: list[Push]):
        self.robot = robot
        self.pushes = list(pushes)
        self.data = robot.model.createData()           # its own: the plant's is the contact model's
        frames = {f.name: k for k, f in enumerate(robot.model.frames)}
        self._joint = [robot.model.frames[frames[p.link]].parentJoint for p in self.pushes]

    def during(self, q_pin: np.ndarray, t0: float, duration: float) -> np.ndarray | None:
        """sum J^T F over the pushes active in [t0, t0 + duration), each times its share of it;
        None when none is."""
        model, data = self.robot.model, self.data
        tau = None
        for p, j in zip(self.pushes, self._joint):
            share = (min(p.end, t0 + duration) - max(p.t, t0)) / duration
            if share <= 1e-9:              # k*T in floating point: a period that only touches the push
                continue
            if tau is None:
                tau = np.zeros(model.nv)
                pin.computeJointJacobians(model, data, q_pin)      # placements too
            J = pin.getJointJacobian(model, data, j, pin.LOCAL_WORLD_ALIGNED)
            r = data.oMi[j].rotation @ model.inertias[j].lever      # joint origin -> centre of mass, world
            J_point = J[:3] - pin.skew(r) @ J[3:]
            tau += share * (J_point.T @ np.asarray(p.force))
        return tau
