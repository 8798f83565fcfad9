"""The robot of a saved run, rebuilt for drawing from the run's meta (its scenario's URDF).

A log stores coordinates in the robot's declared order (``meta["coordinates"]``, e.g.
q = [x0, y0, alpha, beta_L, beta_R, gamma_L, gamma_R] for the planar biped, x0 = world x and
y0 = world z); Pinocchio's q is its depth-first joint order. ``pin_q`` maps one to the
other by joint name. Coordinates the log does not carry (a supported torso's locked base)
are held at the scenario's initial state, where the plant locked them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from biped_adrc.core.errors import ModelError, UserError
from biped_adrc.model.robot import DEFAULT_URDF, Robot, resolve_urdf, scenario_robot
from biped_adrc.run.scenario import Scenario, initial_state

from .geometry import DEFAULT_RGBA, visual_geometry


@dataclass
class DisplayModel:
    robot: Robot                # the unlocked robot of the URDF
    visual: pin.GeometryModel
    index: np.ndarray           # Pinocchio q index of each logged coordinate
    q_rest: np.ndarray          # Pinocchio q of the coordinates not logged
    tip_frames: tuple[int, ...]
    ground_height: float

    @classmethod
    def from_meta(cls, meta: dict) -> "DisplayModel":
        config = meta.get("scenario") or {}
        spec = config.get("robot", {}).get("urdf", DEFAULT_URDF)
        base_dir = _scenario_dir(meta.get("scenario_source"))
        robot = scenario_robot(config.get("robot", {}), base_dir)
        model = robot.model
        coords = list(meta.get("coordinates") or robot.names)
        missing = [c for c in coords if not model.existJointName(c) or model.joints[model.getJointId(c)].nq != 1]
        if missing:
            raise ModelError(f"{spec}: the run's coordinates {missing} are not one-coordinate joints of this URDF")
        index = np.array([model.joints[model.getJointId(c)].idx_q for c in coords], dtype=int)
        q_rest = robot.to_pin(_initial_state(config, meta, robot, base_dir))
        tips = tuple(meta.get("tips") or robot.tip_names)
        tip_frames = tuple(model.getFrameId(t) for t in tips if model.existFrame(t))
        visual = visual_geometry(model, resolve_urdf(spec, base_dir), tips)
        ground = config.get("contact", {}).get("ground_height", 0.0)
        return cls(robot, visual, index, q_rest, tip_frames, float(ground) if isinstance(ground, (int, float)) else 0.0)

    @property
    def model(self) -> pin.Model:
        return self.robot.model

    def pin_q(self, q_logged: np.ndarray) -> np.ndarray:
        """Pinocchio q from one row of a log (NaN, e.g. a run's unlogged tail, keeps the rest pose)."""
        q = self.q_rest.copy()
        row = np.asarray(q_logged, dtype=float)
        ok = np.isfinite(row)
        q[self.index[ok]] = row[ok]
        return q

    @property
    def torso_joint(self) -> int:
        """The deepest joint on every tip's chain (the planar biped's alpha: the torso);
        the first joint of a robot without tips."""
        chains = []
        for f in self.tip_frames:
            j, chain = self.model.frames[f].parentJoint, set()
            while j > 0:
                chain.add(j)
                j = self.model.parents[j]
            chains.append(chain)
        common = set.intersection(*chains) if chains else set()
        return max(common) if common else min(1, self.model.njoints - 1)

    def tip_colors(self) -> list[tuple[float, float, float]]:
        """Each tip's leg colour: the URDF colour of the nearest link on its chain that has
        a <visual> of its own (the planar biped's shanks: left blue, right orange-red); grey
        where none has."""
        colours = []
        for f in self.tip_frames:
            j, rgb = self.model.frames[f].parentJoint, tuple(DEFAULT_RGBA[:3])
            while j > 0:
                own = [g.meshColor for g in self.visual.geometryObjects
                       if g.parentJoint == j and not np.allclose(g.meshColor, DEFAULT_RGBA)]
                if own:
                    rgb = tuple(float(c) for c in own[0][:3])
                    break
                j = self.model.parents[j]
            colours.append(rgb)
        return colours

    def tip_positions(self, data: pin.Data, q_pin: np.ndarray) -> np.ndarray:
        """World positions (k, 3) of the tip frames at ``q_pin``."""
        pin.framesForwardKinematics(self.model, data, q_pin)
        return np.array([data.oMf[f].translation for f in self.tip_frames]).reshape(-1, 3)


def _scenario_dir(source) -> Path | None:
    if isinstance(source, str) and Path(source).is_file():
        return Path(source).resolve().parent
    return None


def _initial_state(config: dict, meta: dict, robot: Robot, base_dir) -> np.ndarray:
    try:
        q0, _ = initial_state(Scenario(config, str(meta.get("scenario_source", "run")), base_dir), robot)
        return np.asarray(q0, dtype=float)
    except UserError:
        return np.zeros(robot.n)
