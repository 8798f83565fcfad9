"""``model = "none"``: no ground at all; the robot falls freely (energy-conservation checks)."""

from __future__ import annotations

from dataclasses import dataclass

import pinocchio as pin

from .base import WORLD, ContactModel


@dataclass(frozen=True)
class NoContactParams:
    """No parameters."""


class NoContact(ContactModel):
    """q'' = ABA(q, q', tau): eq. (1) with F = 0."""

    Params = NoContactParams
    name = "none"
    has_ground = False

    def acceleration(self, q, v, tau):
        return pin.aba(self.model, self.data, q, v, tau, WORLD)

    def end_step(self, q, v, tau):
        self.place_tips(q)
