"""``model = "rigid"``: stance tips as Pinocchio point-contact constraints.

Each tip in stance is a 3-D point constraint (``pin.RigidConstraintModel``, CONTACT_3D,
world-aligned) to an anchor on the ground, so eq. (2)'s R(q, q')lambda is solved for, not
modelled: q'' and lambda come from Pinocchio's proximal constrained dynamics
(``pin.constraintDynamics``, which also copes with the planar robot's empty lateral rows)
with Baumgarte stabilisation  e'' = -K_p e - K_d e'  of the anchor error e.

Events are handled at step boundaries only, the stance set being fixed within an RK4 step:

- touchdown: a free tip at or below the ground moving down joins the stance set; the
  velocity jumps by Pinocchio's impact map (``pin.impulseDynamics``, plastic, r = 0), and a
  stance tip the impulse would pull down is released and the impulse solved again without it;
- lift-off: a stance tip whose normal force would pull (lambda_z < 0) is released;
- friction: a stance tip needing more than mu lambda_z of tangential force is released
  too (sliding is not modelled); it is caught again, with a plastic impact, when it is back
  on the ground moving down. See docs/contact.md for the resulting accuracy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from .base import WORLD, ContactModel, check_nonnegative

LWA = pin.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class RigidParams:
    friction: float = field(default=0.8, metadata={"help": "Coulomb friction coefficient mu; exceeding it releases the tip", "unit": ""})
    restitution: float = field(default=0.0, metadata={"help": "coefficient of restitution of the touchdown impact (0 = plastic)", "unit": ""})
    baumgarte_kp: float = field(default=2500.0, metadata={"help": "Baumgarte position gain K_p of the anchor error", "unit": "1/s^2"})
    baumgarte_kd: float = field(default=100.0, metadata={"help": "Baumgarte velocity gain K_d of the anchor error", "unit": "1/s"})
    ground_height: float = field(default=0.0, metadata={"help": "height h of the ground plane", "unit": "m"})

    def validate(self) -> None:
        check_nonnegative(self, ("friction", "baumgarte_kp", "baumgarte_kd"))
        if not 0.0 <= self.restitution <= 1.0:
            raise ValueError(f"key 'restitution' must be in [0, 1], got {self.restitution!r}")
        if not math.isfinite(self.ground_height):
            raise ValueError(f"key 'ground_height' must be finite, got {self.ground_height!r}")


class RigidContact(ContactModel):
    """Constrained dynamics with an impact map and lift-off / friction release."""

    Params = RigidParams
    name = "rigid"

    def __init__(self, params: RigidParams, robot):
        super().__init__(params, robot)
        self._h = float(params.ground_height)
        self._mu = float(params.friction)
        self._constraints = []
        for f in self.frames:
            frame = self.model.frames[f]
            c = pin.RigidConstraintModel(pin.ContactType.CONTACT_3D, self.model, frame.parentJoint,
                                         frame.placement, 0, pin.SE3.Identity(), LWA)
            c.setBaumgarteCorrectorParameters(pin.BaumgarteCorrectorParameters(params.baumgarte_kp, params.baumgarte_kd))
            self._constraints.append(c)
        # mu > 0: the proximal iterations regularise rank-deficient contact Jacobians.
        self._prox = pin.ProximalSettings(1e-12, 1e-10, 50)
        self._stance: list[int] = []
        self._a0 = None
        self._rebuild()
        self.impacts = 0                 # touchdown impacts applied so far
        self.last_impulse = np.zeros((self.k, 3))

    def _rebuild(self) -> None:
        self._cms = pin.StdVec_RigidConstraintModel()
        self._cds = pin.StdVec_RigidConstraintData()
        for i in self._stance:
            self._cms.append(self._constraints[i])
            self._cds.append(self._constraints[i].createData())
        pin.initConstraintDynamics(self.model, self.data, self._cms, self._cds)

    def _constrained(self, q, v, tau) -> np.ndarray:
        return pin.constraintDynamics(self.model, self.data, q, v, tau, self._cms, self._cds, self._prox)

    def _forces(self) -> np.ndarray:
        F = np.zeros((self.k, 3))
        for j, i in enumerate(self._stance):
            F[i] = self._cds[j].contact_force.linear
        return F

    # --- ContactModel -------------------------------------------------------------------
    def reset(self, q, v):
        super().reset(q, v)
        self.check_start(q, self._h)
        self._stance = []
        self._a0 = None
        self._rebuild()
        self.impacts = 0
        self.last_impulse = np.zeros((self.k, 3))

    def acceleration(self, q, v, tau):
        if not self._stance:
            return pin.aba(self.model, self.data, q, v, tau, WORLD)
        return self._constrained(q, v, tau)

    def begin_step(self, q, v, tau, dt):
        pos, vel, _ = self.tip_state(q, v)
        new = [i for i in range(self.k)
               if i not in self._stance and pos[i, 2] <= self._h + 1e-9 and vel[i, 2] <= 0.0]
        if new:
            for i in new:
                c = self._constraints[i]
                c.joint2_placement = pin.SE3(np.eye(3), np.array([pos[i, 0], pos[i, 1], self._h]))
            self._stance = sorted(self._stance + new)
            v = self._impact(q, v, new)
            self.impacts += 1
            if self.params.restitution > 0.0:          # bouncing tips leave the ground at once
                _, vel, _ = self.tip_state(q, v)
                up = [i for i in self._stance if vel[i, 2] > 1e-9]
                if up:
                    self._stance = [i for i in self._stance if i not in up]
                    self._rebuild()
        # Lift-off and friction: drop the worst violator until the stance set is consistent.
        # The last solve is the step's first RK4 stage (first_acceleration reuses it).
        self._a0 = None
        while self._stance:
            self._a0 = self._constrained(q, v, tau).copy()
            F = self._forces()
            worst, excess = None, 1e-9
            for i in self._stance:
                fx, fy, fz = F[i]
                over = max(-fz, math.hypot(fx, fy) - self._mu * fz)
                if over > excess:
                    worst, excess = i, over
            if worst is None:
                break
            self._stance.remove(worst)
            self._rebuild()
            self._a0 = None
        return v

    def _impact(self, q, v, new):
        """The velocity after the touchdown of tips ``new``: Pinocchio's impulse dynamics with
        every stance tip held, less those the impulse would pull down (a tip on the ground
        pushes, never pulls: it leaves the stance set and the impulse is solved again)."""
        while True:
            self._rebuild()
            after = pin.impulseDynamics(self.model, self.data, q, v, self._cms, self._cds,
                                        self.params.restitution, self._prox).copy()
            self.last_impulse = self._forces()
            pulled = [i for i in self._stance if i not in new and self.last_impulse[i, 2] < 0.0]
            if not pulled:
                return after
            self._stance = [i for i in self._stance if i not in pulled]

    def first_acceleration(self, q, v, tau):
        return self._a0 if self._a0 is not None else self.acceleration(q, v, tau)

    def end_step(self, q, v, tau):
        if self._stance:
            self._constrained(q, v, tau)
        self._tip_forces = self._forces()
        self._in_contact = np.zeros(self.k, dtype=bool)
        self._in_contact[self._stance] = True
        self.place_tips(q)

    @property
    def stance(self) -> list[int]:
        return list(self._stance)
