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
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..core.errors import ConfigError
from ..core.params import build
from .robot import Robot


@dataclass(frozen=True)
class Push:
    """One ``[[push]]`` table."""

    link: str = field(metadata={"help": "a link of the plant's URDF (a wrong name's error lists them)", "unit": ""})
    t: float = field(metadata={"help": "when the push starts", "unit": "s"})
    duration: float = field(metadata={"help": "how long it lasts", "unit": "s"})
    force: tuple[float, ...] = field(metadata={
        "help": "[fx, fy, fz] in the world frame, at the link's centre of mass", "unit": "N"})

    def validate(self) -> None:
        for key in ("t", "duration"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"key '{key}' must be a number of seconds >= 0, got {value!r}")
        if len(self.force) != 3 or not all(map(math.isfinite, self.force)):
            raise ValueError(f"key 'force' needs 3 numbers [fx, fy, fz] (N, world frame), got {list(self.force)!r}")

    @property
    def end(self) -> float:
        return self.t + self.duration


def pushes_from(table, where: str) -> tuple[Push, ...]:
    """The ``[[push]]`` array of a scenario (one table alone counts as one push), each row
    checked by :class:`Push`; :func:`on_links` checks the links against the plant."""
    if table is None:
        return ()
    if isinstance(table, dict):
        table = [table]
    if not isinstance(table, list):
        raise ConfigError("must be an array of tables ([[push]])", where)
    for i, row in enumerate(table):
        if not isinstance(row, dict):
            raise ConfigError("must be a table with link, t, duration, force", f"{where}[{i}]")
    return tuple(build(Push, row, f"{where}[{i}]") for i, row in enumerate(table))


def on_links(pushes: tuple[Push, ...], robot: Robot, where: str) -> list[Push]:
    """``pushes``, each on a link of the plant ``robot``."""
    bodies = {f.name for f in robot.model.frames if f.type == pin.FrameType.BODY and f.parentJoint > 0}
    for i, p in enumerate(pushes):
        if p.link not in bodies:
            raise ConfigError(f"{p.link!r} is not a link of the plant; links: {', '.join(sorted(bodies))}",
                              f"{where}[{i}] link")
    return list(pushes)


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
