"""Which robot coordinate follows which leg-joint signal (hip, knee, ankle of each leg).

A mapping entry is ``"COORD=signal:sign"``: coordinate COORD of the robot follows ``sign``
times the signal (flexion positive, see docs/reference.md). Coordinates left out hold 0,
their value in the neutral configuration. Known robots have a default mapping whose signs
were checked against their leg-tip kinematics (tests/test_references.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from biped_adrc.api import ConfigError
from biped_adrc.model.robot import Robot  # beyond the API: the nominal model's base coordinates and source

SIGNALS = ("hip_L", "hip_R", "knee_L", "knee_R", "ankle_L", "ankle_R")
JOINT_KINDS = ("hip", "knee", "ankle")
SYNTAX = ('mapping = ["COORD=signal:sign", ...] with signal one of ' + ", ".join(SIGNALS)
          + ' and sign +1 or -1, e.g. "FL_HFE=hip_L:-1"')
WHERE = "[reference] mapping"


@dataclass(frozen=True)
class DefaultMapping:
    robot: str
    entries: tuple[str, ...]
    held: tuple[str, ...] = ()      # joints of that robot that hold 0

    def fits(self, joints: set[str]) -> bool:
        return joints == {e.split("=")[0] for e in self.entries} | set(self.held)


DEFAULTS = (
    # urdf/planar_biped.urdf: beta = hip flexion, gamma = knee flexion, as in the data.
    DefaultMapping("planar_biped", ("beta_L=hip_L:+1", "beta_R=hip_R:+1",
                                    "gamma_L=knee_L:+1", "gamma_R=knee_R:+1")),
    # example-robot-data bolt: HFE and KFE turn about +y, so hip flexion (foot forward) is a
    # negative HFE angle and knee flexion (foot back) a positive KFE angle; HAA holds 0.
    DefaultMapping("bolt", ("FL_HFE=hip_L:-1", "FR_HFE=hip_R:-1",
                            "FL_KFE=knee_L:+1", "FR_KFE=knee_R:+1"), held=("FL_HAA", "FR_HAA")),
    # example-robot-data talos_reduced: leg joints 3 (hip pitch), 4 (knee), 5 (ankle pitch)
    # turn about +y, so flexion is negative at the hip and ankle (dorsiflexion lifts the toes)
    # and positive at the knee; every other joint (hip yaw and roll, ankle roll, torso, arms,
    # grippers, head) holds 0.
    DefaultMapping("talos_reduced", tuple(
        f"leg_{side}_{j}_joint={signal}_{leg}:{sign}" for side, leg in (("left", "L"), ("right", "R"))
        for j, signal, sign in ((3, "hip", "-1"), (4, "knee", "+1"), (5, "ankle", "-1"))),
        held=tuple(f"leg_{side}_{j}_joint" for side in ("left", "right") for j in (1, 2, 6))
        + ("torso_1_joint", "torso_2_joint", "gripper_left_joint", "gripper_right_joint", "head_1_joint", "head_2_joint")
        + tuple(f"arm_{side}_{j}_joint" for side in ("left", "right") for j in range(1, 8))),
)


@dataclass(frozen=True)
class JointMap:
    """Coordinates (declared-order indices) driven by a signal, with the signal's joint kind
    (0 hip, 1 knee, 2 ankle), leg (0 left, 1 right) and sign."""

    index: np.ndarray
    kind: np.ndarray
    leg: np.ndarray
    sign: np.ndarray


def _parse(entry: str, robot: Robot, joints: tuple[str, ...]) -> tuple[int, str, float]:
    coord, _, rest = entry.partition("=")
    signal, _, sign_text = rest.partition(":")
    coord, signal, sign_text = coord.strip(), signal.strip(), sign_text.strip()
    try:
        sign = float(sign_text)
    except ValueError:
        sign = 0.0
    if not coord or signal not in SIGNALS or sign not in (1.0, -1.0):
        raise ConfigError(f"entry {entry!r} is not COORD=signal:sign; {SYNTAX}", WHERE)
    if coord not in joints:
        base = " (base coordinates follow the leg kinematics)" if coord in robot.names else ""
        raise ConfigError(f"entry {entry!r}: {coord!r} is not a joint of {robot.source}{base}; "
                          f"joints: {', '.join(joints)}", WHERE)
    return robot.names.index(coord), signal, sign


def resolve(robot: Robot, mapping: tuple[str, ...], plugin: str) -> JointMap:
    """The mapping of ``robot``: the one given, else the default of a known robot."""
    base = {robot.names[i] for i in robot.base_index}
    joints = tuple(c for c in robot.names if c not in base)
    if not mapping:
        default = next((d for d in DEFAULTS if d.fits(set(joints))), None)
        if default is None:
            raise ConfigError(f"{plugin}: no default joint mapping for {robot.source} "
                              f"(joints: {', '.join(joints)}); give {SYNTAX}", WHERE)
        mapping = default.entries
    parsed = [_parse(e, robot, joints) for e in mapping]
    index = [p[0] for p in parsed]
    if len(set(index)) != len(index):
        twice = sorted({robot.names[i] for i in index if index.count(i) > 1})
        raise ConfigError(f"{', '.join(twice)} mapped more than once", WHERE)
    kinds = [JOINT_KINDS.index(s.split("_")[0]) for _, s, _ in parsed]
    legs = [0 if s.endswith("_L") else 1 for _, s, _ in parsed]
    return JointMap(np.array(index, dtype=np.intp), np.array(kinds, dtype=np.intp),
                    np.array(legs, dtype=np.intp), np.array([p[2] for p in parsed]))
