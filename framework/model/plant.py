"""The simulated robot: rigid-body dynamics (ABA/CRBA), ground contact and fixed-step RK4.

The paper (section 8) integrates the biped with the fixed-step fourth-order Runge-Kutta
method at 5 ms; so does :class:`Plant` by default, one RK4 step per control period, the
command u held over the step (zero-order hold), tau = S u with S the selection of the
actuated coordinates (eq. 3: tau enters as M^-1 tau). The plant never reads a clock.

Internally the state is kept in Pinocchio's joint order, so an RK4 stage is one contact
model call (kinematics, J^T F, one ABA) with no permutation; the declared order
(q = [x0, y0, alpha, beta_L, beta_R, gamma_L, gamma_R]) is restored at the step boundary.
A contact model with a compiled step (``[contact] step = "native"``, contact/compliant_native.py)
takes the whole step, sub-steps included, in one call on the same buffers.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from ..core.outcomes import PlantDiverged, PlantFell, RunEnded
from .contact.base import ContactModel
from .fall import FallParams, FallWatch
from .push import Push, PushForces
from .robot import Robot

# Section 8's initial state, declared order; beta_R(0) (not given in the paper) is solved by
# paper_initial_state() so that the right tip rests on the ground.
PAPER_Q0 = (0.0, 1.3749, 0.04, -0.11, None, 0.1696, 0.1616)
PAPER_V0 = (0.1, -0.05, -0.06, -0.6, 0.0, -0.06, 0.0)
PAPER_BETA_R = -0.08736        # rad: the root above, on the paper's robot
# How often a free robot is checked for a fall (fall.py), in simulated time: a fall takes
# hundreds of milliseconds, and a check every step would cost a quarter of a tick.
FALL_CHECK_S = 0.05


class Plant:
    """The true robot: rigid-body dynamics (Robot: ABA/CRBA), ground contact, fixed-step RK4."""

    def __init__(self, robot: Robot, contact: ContactModel, actuated: np.ndarray, pushes: tuple[Push, ...] = (),
                 watch_fall: bool = True, fall: FallParams | None = None):
        self.robot = robot
        self.contact = contact
        self.pushes = tuple(pushes)
        self.fall = fall if fall is not None else FallParams()
        self._push_forces = PushForces(robot, list(pushes)) if pushes else None
        # A free robot on a ground is watched for a fall (fall.py: the rules that always hold,
        # and those of ``fall``, the scenario's [fall]); a held base cannot fall.
        watched = watch_fall and len(robot.base_index) and contact.has_ground
        self._fall = FallWatch(robot, getattr(contact.params, "ground_height", 0.0),
                               self.fall.torso_min_height) if watched else None
        self._next_fall_check = 0.0
        self.on_end = None      # called with the RunEnded (a fall, a blow-up) the plant is about to raise
        self.n = robot.n
        self.actuated = np.asarray(actuated, dtype=int)
        self._decl_pin = robot.from_pin(np.arange(self.n))                 # declared -> Pinocchio index
        self._act_pin = self._decl_pin[self.actuated]                      # the actuated ones
        self._tau = np.zeros(self.n)
        self.t = 0.0
        # RK4 work space, Pinocchio order: B's rows are q, v and the four stage accelerations;
        # X holds one stage state [q; v]. Row views are made once (they cost as much as a stage's
        # arithmetic); the contact model gets views and must not keep them.
        self._B = np.zeros((6, self.n))
        self._X = np.zeros((2, self.n))
        self._rows = tuple(self._B)
        self._xrows = tuple(self._X)
        self._coef: dict[float, tuple[np.ndarray, ...]] = {}
        self._last_schedule: tuple = (None, None)
        self._native = contact.native_step            # the whole step compiled, or None
        if self._native is not None:
            self._native.bind(self._rows[0], self._rows[1], self._tau)
            if self._fall is not None:
                self._native.watch_points(self._fall.point_joints, self._fall.point_offsets)

    # --- state ------------------------------------------------------------------------
    def reset(self, q0: np.ndarray, v0: np.ndarray, t0: float = 0.0) -> None:
        q0 = np.asarray(q0, dtype=float)
        v0 = np.asarray(v0, dtype=float)
        if q0.shape != (self.n,) or v0.shape != (self.n,):
            raise ValueError(f"initial state needs {self.n} positions and velocities, got {q0.shape} and {v0.shape}")
        self.t = float(t0)
        self._next_fall_check = self.t + FALL_CHECK_S - 1e-9
        self._B[:] = 0.0
        self._B[0] = self.robot.to_pin(q0)
        self._B[1] = self.robot.to_pin(v0)
        self.contact.reset(self._rows[0], self._rows[1])

    @property
    def q(self) -> np.ndarray:
        """Positions, declared order (a new array)."""
        return self._rows[0][self._decl_pin]

    @property
    def v(self) -> np.ndarray:
        """Velocities, declared order (a new array)."""
        return self._rows[1][self._decl_pin]

    @property
    def tip_forces(self) -> np.ndarray:
        """(k, 3) world contact forces at the end of the last step (a new array)."""
        return self.contact.tip_forces

    @property
    def tip_positions(self) -> np.ndarray:
        """(k, 3) world positions of the tips at the end of the last step (a new array)."""
        return self.contact.tip_positions

    @property
    def in_contact(self) -> np.ndarray:
        return self.contact.in_contact

    def max_stable_step(self) -> float:
        """Largest stable RK4 step of the ground model at the current configuration."""
        return self.contact.max_stable_step(self._rows[0])

    def stable_at(self, dt: float) -> bool:
        """Whether an RK4 step of dt keeps the contact modes at the current state stable."""
        return self.contact.stable_at(self._rows[0], dt)

    def energy(self) -> float:
        return self.robot.energy(self.q, self.v)

    # --- dynamics ---------------------------------------------------------------------
    def generalised_force(self, u: np.ndarray) -> np.ndarray:
        """tau = S u in Pinocchio order (a buffer the next call overwrites)."""
        tau = self._tau
        tau[self._act_pin] = u
        return tau

    def state_derivative(self, q: np.ndarray, v: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q', q'') in declared order, with the contact state as it stands now."""
        qp, vp = self.robot.to_pin(np.asarray(q, float)).copy(), self.robot.to_pin(np.asarray(v, float)).copy()
        a = self.contact.acceleration(qp, vp, self.generalised_force(u).copy())
        return np.array(v, dtype=float), self.robot.from_pin(np.array(a))

    def step(self, u: np.ndarray, duration: float, dt: float) -> None:
        """Hold ``u`` over ``duration`` with RK4 sub-steps of duration/round(duration/dt)."""
        nsub, h, (C2, C3, C4, Cf) = self._schedule(duration, dt)
        tau = self._tau
        if self._push_forces is not None:      # pushes (push.py): J^T F held over the step
            tau[:] = 0.0
            extra = self._push_forces.during(self._rows[0], self.t, duration)
            if extra is not None:
                tau += extra
            tau[self._act_pin] += u
        else:
            tau[self._act_pin] = u              # generalised_force(u)
        if self._native is not None:
            if not self._native.step():
                self._end(self._diverged(duration))
            self.t += duration
            if self._fall is not None and self.t >= self._next_fall_check:
                self._watch_fall()
            return
        contact = self.contact
        acc = contact.acceleration
        B, X = self._B, self._X
        q, v, a1, a2, a3, a4 = self._rows
        xq, xv = self._xrows
        for _ in range(nsub):       # (row[...] = x: the cheapest copy into a row)
            v_start = contact.begin_step(q, v, tau, h)
            if v_start is not v:
                v[...] = v_start
            a1[...] = contact.first_acceleration(q, v, tau)
            C2.dot(B, out=X)
            a2[...] = acc(xq, xv, tau)
            C3.dot(B, out=X)
            a3[...] = acc(xq, xv, tau)
            C4.dot(B, out=X)
            a4[...] = acc(xq, xv, tau)
            Cf.dot(B, out=X)
            B[:2] = X
            contact.end_step(q, v, tau)
        if not math.isfinite(v.dot(v)):
            self._end(self._diverged(duration))
        self.t += duration
        if self._fall is not None and self.t >= self._next_fall_check:
            self._watch_fall()

    def _watch_fall(self) -> None:
        self._next_fall_check = self.t + FALL_CHECK_S - 1e-9      # k*T in floating point
        try:
            if self._native is not None:     # the placements the compiled step ended with
                self._fall.judge(self._native.heights(), self.t)
            else:
                self._fall.check(self._rows[0], self.t)
        except PlantFell as exc:
            self._end(exc)

    def _end(self, outcome: RunEnded) -> None:
        """Raise ``outcome``, told to ``on_end`` first: a plant in an emulator's process tells
        its host so (emulator_process.py), whose replies then stop."""
        if self.on_end is not None:
            self.on_end(outcome)
        raise outcome

    def _diverged(self, duration: float) -> PlantDiverged:
        return PlantDiverged(f"the simulated robot blew up in the step from t = {self.t:.3f} s to "
                             f"{self.t + duration:.3f} s: an unstable closed loop, or too large a physics_dt "
                             f"for the ground (a smaller one or a softer ground helps there)")

    def _schedule(self, duration: float, dt: float):
        """(number of sub-steps, their size, RK4 coefficients) of a step; the last one is kept
        (and handed to the compiled step)."""
        key = (duration, dt)
        if self._last_schedule[0] != key:
            nsub = max(1, int(round(duration / dt)))
            h = duration / nsub
            self._last_schedule = (key, (nsub, h, self._butcher(h)))
            if self._native is not None:
                self._native.schedule(h, nsub)
        return self._last_schedule[1]

    def _butcher(self, h: float) -> tuple[np.ndarray, ...]:
        """Classical RK4 for q' = v, v' = a as row combinations of B = [q, v, a1, a2, a3, a4]:
        each stage state (and the update) is one small matrix product."""
        coef = self._coef.get(h)
        if coef is None:
            hh, h2 = 0.5 * h, h * h
            C2 = np.array([[1, hh, 0, 0, 0, 0], [0, 1, hh, 0, 0, 0]], dtype=float)
            C3 = np.array([[1, hh, h2 / 4, 0, 0, 0], [0, 1, 0, hh, 0, 0]], dtype=float)
            C4 = np.array([[1, h, 0, h2 / 2, 0, 0], [0, 1, 0, 0, h, 0]], dtype=float)
            Cf = np.array([[1, h, h2 / 6, h2 / 6, h2 / 6, 0], [0, 1, h / 6, h / 3, h / 3, h / 6]], dtype=float)
            coef = self._coef[h] = (C2, C3, C4, Cf)
        return coef


def paper_initial_state(robot: Robot | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Section 8's initial state (q0, v0), declared order, for the planar biped.

    The paper does not give beta_R(0); it is the root near -0.09 rad of tip_R(q0).z = 0
    (the other is 0.328 rad), so the right tip rests on the ground: beta_R(0) ~ -0.08736 rad,
    close to the gait reference's stance-hip angle, with zero rate. The left tip then starts
    6.2 mm above the ground. A robot whose legs are too long for any such root (a plant of
    other lengths, [plant_perturbation]) keeps that angle and its torso is raised instead, by
    what puts the right tip on the ground.
    """
    if robot is None:
        robot = Robot.from_urdf("planar_biped.urdf")
    i_bR = robot.names.index("beta_R")
    right = robot.tip_names.index("tip_R")
    q0 = np.array([0.0 if x is None else x for x in PAPER_Q0])

    def height(beta_r: float) -> float:
        q = q0.copy()
        q[i_bR] = beta_r
        return float(robot.tip_positions(q)[right, 2])

    if height(-0.3) * height(0.0) < 0.0:
        q0[i_bR] = brentq(height, -0.3, 0.0, xtol=1e-14)
    else:
        q0[i_bR] = PAPER_BETA_R
        q0[robot.names.index("y0")] -= height(PAPER_BETA_R)
    return q0, np.array(PAPER_V0)
