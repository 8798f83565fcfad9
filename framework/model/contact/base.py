"""Ground contact interface: the switched leg-tip forces F of the paper's section 2.

A contact model owns the plant's equations of motion, q'' = b(q, q', M(q), F, tau) of
eq. (1)-(2): it evaluates the acceleration with the ground forces at each Runge-Kutta
stage, and handles the discrete events (touchdown, lift-off, slipping) only at the step
boundaries, where the plant calls ``begin_step`` and ``end_step``. Within one step the set
of tips in contact and any contact state (anchors) stay frozen.

Every array here is in Pinocchio's joint order (the plant permutes once per step, not per
stage); forces are world-frame (x, y, z), z vertical, one row per tip.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np
import pinocchio as pin

from ...core.errors import ConfigError
from ..robot import Robot

# ABA in Pinocchio's WORLD convention: identical accelerations, fewer frame changes.
WORLD = pin.Convention.WORLD


def check_nonnegative(params, keys) -> None:
    """ValueError naming the first of ``keys`` whose value in ``params`` is not a finite
    number >= 0 (None, an unset optional key, passes)."""
    for key in keys:
        value = getattr(params, key)
        if value is not None and not (value >= 0 and math.isfinite(value)):
            raise ValueError(f"key '{key}' must be a finite number >= 0, got {value!r}")


class ContactModel(ABC):
    """Base class: the hooks a ground model overrides.

    Subclasses set ``Params`` (a frozen dataclass) and take ``(params, robot)``. Each model
    keeps its own ``pin.Data`` so that no other user of ``robot`` disturbs it.
    """

    Params: type
    name: str = ""
    #: A model whose whole RK4 step is compiled (compliant_native.py) sets this; the plant then
    #: calls it once a step instead of the hooks below.
    native_step = None
    #: Whether there is a ground at all (``ground_height`` of the params, else 0): a free robot
    #: is then watched for a fall (fall.py).
    has_ground = True
    #: Which implementation of the step runs, for the run's header ('' when there is one only).
    step_note = ""

    def __init__(self, params, robot: Robot):
        self.params = params
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.frames = list(robot.tip_frames)
        self.k = len(self.frames)
        self._tip_forces = np.zeros((self.k, 3))
        self._in_contact = np.zeros(self.k, dtype=bool)
        self._tip_positions = np.full((self.k, 3), np.nan)

    @property
    def tip_forces(self) -> np.ndarray:
        """(k, 3) world-frame ground forces on the tips at the end of the last step (a new
        array: an override must not hand out its own buffer either)."""
        return self._tip_forces.copy()

    @property
    def in_contact(self) -> np.ndarray:
        """(k,) True for the tips the ground is holding at the end of the last step (a new array)."""
        return self._in_contact.copy()

    @property
    def tip_positions(self) -> np.ndarray:
        """(k, 3) world positions of the tips at the end of the last step (or at the reset): the
        truth a run logs, so that its slip and footprints need no model (a new array)."""
        return self._tip_positions.copy()

    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        """Start from the state (q, v): forget anchors and stance sets, then classify."""
        self._tip_forces = np.zeros((self.k, 3))
        self._in_contact = np.zeros(self.k, dtype=bool)
        self.place_tips(q)

    def begin_step(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dt: float) -> np.ndarray:
        """Events at the start of a step of size ``dt`` (impacts); returns the velocity to
        integrate from (``v`` itself when unchanged)."""
        return v

    def first_acceleration(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """The first RK4 stage, at the state ``end_step``/``reset`` last saw (a model may
        reuse what it computed there)."""
        return self.acceleration(q, v, tau)

    @abstractmethod
    def acceleration(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """q'' under the generalised force ``tau`` and the ground (one RK4 stage)."""

    def end_step(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> None:
        """Update the contact state at the end of a step, and ``tip_forces``/``in_contact``.
        ``q`` and ``v`` are views the plant reuses: do not keep them."""

    def max_stable_step(self, q: np.ndarray) -> float:
        """Largest stable RK4 step at configuration q (inf: the ground adds no stiffness)."""
        return math.inf

    def stable_at(self, q: np.ndarray, dt: float) -> bool:
        """Whether an RK4 step of dt is stable for this contact at q."""
        return dt <= self.max_stable_step(q)

    # --- helpers ----------------------------------------------------------------------
    def place_tips(self, q: np.ndarray) -> None:
        """``tip_positions`` at configuration q (Pinocchio order), for a model whose step does
        not compute them anyway."""
        pin.framesForwardKinematics(self.model, self.data, q)
        for i, f in enumerate(self.frames):
            self._tip_positions[i] = self.data.oMf[f].translation
    def check_start(self, q: np.ndarray, ground_height: float, tolerance: float = 0.01) -> None:
        """Refuse an initial state with a tip deep in the ground (a wrong ground height or
        initial state would otherwise launch the robot)."""
        pin.framesForwardKinematics(self.model, self.data, q)
        for name, f in zip(self.robot.tip_names, self.frames):
            z = float(self.data.oMf[f].translation[2])
            if z < ground_height - tolerance:
                raise ConfigError(f"tip '{name}' starts {ground_height - z:.3f} m below the ground "
                                  f"(ground_height = {ground_height:g} m); lower ground_height or change the initial state",
                                  "[contact]")

    def tip_state(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
        """World positions (k, 3), velocities (k, 3) and 6 x nv LOCAL_WORLD_ALIGNED
        Jacobians of the tips, Pinocchio order (not for the RK4 stages: it allocates)."""
        m, d = self.model, self.data
        pin.computeJointJacobians(m, d, q)
        pos = np.empty((self.k, 3))
        vel = np.empty((self.k, 3))
        jac = []
        for i, f in enumerate(self.frames):
            pos[i] = pin.updateFramePlacement(m, d, f).translation
            J = pin.getFrameJacobian(m, d, f, pin.LOCAL_WORLD_ALIGNED)
            vel[i] = J[:3].dot(v)
            jac.append(J)
        return pos, vel, jac

