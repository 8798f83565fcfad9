"""A plant built differently from the controller's model: ``[plant_perturbation]``.

The robot the simulator (or an emulator) integrates is the scenario's ``[robot]`` with these
changes applied to its Pinocchio model when it is built; the nominal model, and with it
every observer, controller and tuner, never sees them. Each key is one value for every
link, or a table of link name -> value (the others unchanged):

- ``mass_scale``: each link's mass, and its rotational inertia with it (the same shape,
  denser);
- ``inertia_scale``: each link's rotational inertia about its centre of mass alone;
- ``com_shift`` (m): each link's centre of mass moved along the link, towards its children
  (its child joints or tips; the torso: towards the hips);
- ``length_scale``: each link's length -- the placements of its child joints and tips and
  its centre of mass lever -- and its rotational inertia by the square (a rod of the same
  mass);
- ``friction_scale``: the ground's friction coefficient.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..core.errors import ConfigError
from .robot import Robot

Scale = float | dict


def _per_link(help_: str, default: float, unit: str = "") -> object:
    return field(default=default, metadata={"help": help_, "unit": unit})


@dataclass(frozen=True)
class PlantPerturbation:
    mass_scale: Scale = _per_link("each link's mass (and rotational inertia): one factor, or {link = factor, ...}", 1.0)
    inertia_scale: Scale = _per_link("each link's rotational inertia about its centre of mass: one factor or per link",
                                     1.0)
    com_shift: Scale = _per_link("each link's centre of mass moved along the link, towards its children", 0.0, "m")
    length_scale: Scale = _per_link("each link's length (child joints, tips, centre of mass; inertia by the "
                                    "square): one factor or per link", 1.0)
    friction_scale: float = field(default=1.0, metadata={"help": "the ground's friction coefficient, scaled", "unit": ""})

    def validate(self) -> None:
        for key in ("mass_scale", "inertia_scale", "length_scale", "com_shift"):
            value = getattr(self, key)
            values = value.values() if isinstance(value, dict) else [value]
            for v in values:
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    raise ValueError(f"key '{key}' takes a number or a table of link = number, got {value!r}")
                if key != "com_shift" and not v > 0:
                    raise ValueError(f"key '{key}' must be positive, got {value!r}")
        if not (self.friction_scale >= 0 and math.isfinite(self.friction_scale)):
            raise ValueError(f"key 'friction_scale' must be a finite number >= 0, got {self.friction_scale}")

    @property
    def is_identity(self) -> bool:
        return all(getattr(self, k) in (1.0, {}) for k in ("mass_scale", "inertia_scale", "length_scale")) \
            and self.com_shift in (0.0, {}) and self.friction_scale == 1.0


def link_joints(robot: Robot) -> dict[str, int]:
    """Link (body frame) name -> the joint it moves with, for the links that carry mass."""
    m = robot.model
    return {f.name: f.parentJoint for f in m.frames
            if f.type == pin.FrameType.BODY and f.parentJoint > 0 and m.inertias[f.parentJoint].mass > 0
            and f.placement.isIdentity()}


def perturbed(robot: Robot, p: PlantPerturbation, where: str = "[plant_perturbation]") -> Robot:
    """A copy of ``robot`` with ``p`` applied to its model (``robot`` is unchanged)."""
    if p.is_identity:
        return robot
    links = link_joints(robot)
    for key in ("mass_scale", "inertia_scale", "com_shift", "length_scale"):
        value = getattr(p, key)
        bad = sorted(set(value) - set(links)) if isinstance(value, dict) else []
        if bad:
            raise ConfigError(f"no link '{bad[0]}' carries mass; links: {', '.join(links)}", f"{where} {key}")
    model = robot.model.copy()
    factor = lambda value, link, unit: value.get(link, unit) if isinstance(value, dict) else value
    for link, j in links.items():
        s_len = factor(p.length_scale, link, 1.0)
        children = [c for c in range(j + 1, model.njoints) if model.parents[c] == j]
        tips = [f for f in range(len(model.frames)) if model.frames[f].parentJoint == j
                and not model.frames[f].placement.isIdentity()]
        inertia = model.inertias[j]
        lever = np.array(inertia.lever)
        axis = _along(lever, [np.array(model.jointPlacements[c].translation) for c in children]
                      + [np.array(model.frames[f].placement.translation) for f in tips])
        mass = inertia.mass * factor(p.mass_scale, link, 1.0)
        rot = np.array(inertia.inertia) * factor(p.mass_scale, link, 1.0) * factor(p.inertia_scale, link, 1.0) * s_len ** 2
        lever = lever * s_len + factor(p.com_shift, link, 0.0) * axis
        model.inertias[j] = pin.Inertia(mass, lever, rot)
        if s_len != 1.0:
            for c in children:
                placement = model.jointPlacements[c]
                model.jointPlacements[c] = pin.SE3(placement.rotation, np.array(placement.translation) * s_len)
            for f in tips:
                frame = model.frames[f]
                frame.placement = pin.SE3(frame.placement.rotation, np.array(frame.placement.translation) * s_len)
                model.frames[f] = frame
    return Robot(model, robot.description, robot.source)


def _along(lever: np.ndarray, towards: list[np.ndarray]) -> np.ndarray:
    """The unit vector along a link, towards its children (else along its centre of mass)."""
    if towards:
        d = np.mean(towards, axis=0)
    else:
        d = lever
    norm = float(np.linalg.norm(d))
    return d / norm if norm > 1e-12 else np.zeros(3)
