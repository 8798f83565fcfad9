"""What the HZD controllers share: their gains, the reference they need (an HZDReference,
told through Controller.attach) and the map between the outputs' order (stance hip, swing
hip, stance knee, swing knee) and the actuated coordinates'."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from biped_adrc.api import ConfigError, Controller, bandwidth_poles, check_hurwitz, controller_gains
from biped_adrc.hzd import HZDReference  # beyond the API: the virtual constraints this law runs on (framework/hzd)


@dataclass(frozen=True)
class OutputGains:
    bandwidth: float = field(default=20.0, metadata={"help": "the outputs' error poles at -bandwidth (double)", "unit": "rad/s"})
    gains: tuple[float, ...] = field(default=(), metadata={"help": "explicit [k_p, k_d] of every output; overrides bandwidth"})

    def validate(self) -> None:
        if self.gains and len(self.gains) != 2:
            raise ValueError(f"key 'gains' needs 2 values [k_p, k_d], got {len(self.gains)}")
        if not self.bandwidth > 0:
            raise ValueError(f"key 'bandwidth' must be positive, got {self.bandwidth}")


class OutputController(Controller):
    """Base of a law on the virtual constraints' outputs y = h(q): y'' = -k_p y - k_d y'."""

    name = ""

    def __init__(self, params, context):
        super().__init__(params, context)
        k = np.asarray(params.gains, float) if params.gains else controller_gains(bandwidth_poles(params.bandwidth, 2))
        check_hurwitz(np.array([[0.0, 1.0], [-k[0], -k[1]]]), "the outputs' error dynamics")
        self.kp, self.kd = float(k[0]), float(k[1])
        self.reference: HZDReference | None = None
        self.u_prev = np.zeros(context.m)

    def attach(self, reference) -> None:
        if not isinstance(reference, HZDReference):
            raise ConfigError(f"controller '{self.name}' needs the virtual constraints of reference.name = \"hzd\"",
                              "[reference] name")
        vc = reference.constraints
        act = list(self.context.actuated)
        if sorted(act) != sorted(int(i) for i in vc.outputs[0]):
            raise ConfigError(f"controller '{self.name}' drives the hips and knees alone: set actuation.mode = \"joints\"",
                              "[actuation] mode")
        self.reference = reference
        self.order = [np.array([act.index(int(i)) for i in out]) for out in vc.outputs]   # output i -> u index

    def reset(self) -> None:
        self.u_prev = np.zeros(self.context.m)

    def gains(self) -> dict[str, np.ndarray]:
        """[k_p, k_d] of the outputs' law, one row per output (per driven joint)."""
        return {"K_outputs": np.tile([self.kp, self.kd], (self.context.m, 1))}

    def saturated(self, u_applied: np.ndarray) -> None:
        self.u_prev = np.array(u_applied, dtype=float)

    def to_command(self, u_out: np.ndarray, stance: int) -> np.ndarray:
        u = np.empty(self.context.m)
        u[self.order[stance]] = u_out
        return u
