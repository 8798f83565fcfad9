"""Pole placement by Ackermann's formula (eq. 15) for the controller gain K and, on the
dual pair, for the GPI observer injection gains (H, L) of extension order p."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from biped_adrc.api import Design, Tuner, bandwidth_poles, check_hurwitz, controller_gains, observer_gains


@dataclass(frozen=True)
class AckermannParams:
    order: int = field(default=2, metadata={"help": "GPI extension order p (p + 1 extended states)"})
    observer_bandwidth: float = field(default=40.0, metadata={"help": "observer poles at -w_o", "unit": "rad/s"})
    controller_bandwidth: float = field(default=20.0, metadata={"help": "controller poles at -w_c", "unit": "rad/s"})

    def validate(self) -> None:
        if self.order < 0:
            raise ValueError(f"key 'order' must be >= 0, got {self.order}")


class AckermannTuner(Tuner):
    Params = AckermannParams

    def design(self) -> Design:
        p = self.params
        n = self.context.n
        lo = observer_gains(bandwidth_poles(p.observer_bandwidth, p.order + 3))
        k = controller_gains(bandwidth_poles(p.controller_bandwidth, 2))
        A_o = np.eye(p.order + 3, k=1)
        A_o[:, 0] -= lo
        eig_o = check_hurwitz(A_o, "observer error dynamics")
        eig_c = check_hurwitz(np.array([[0.0, 1.0], [-k[0], -k[1]]]), "controller error dynamics")
        return Design("ackermann", np.tile(lo[:2], (n, 1)), np.tile(lo[2:], (n, 1)), np.tile(k, (n, 1)),
                      {"observer_eigenvalues": eig_o.tolist(), "controller_eigenvalues": eig_c.tolist()})
