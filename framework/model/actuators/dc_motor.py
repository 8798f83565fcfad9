"""A DC motor behind a gear train: voltage in, joint torque out (back-EMF and winding
resistance included). Used for the Lynxmotion Brat's HS-422 servos converted to plain DC
motors (paper section 9: driven through L293D bridges from PWM plus a direction bit).

    i   = (V - k_e N w) / R                 (the winding's inductance is neglected: L/R ~ 0.1 ms)
    tau = eta N k_t i - b w                 at the joint, w the joint velocity

Parameters from the HS-422 datasheet at 6 V: stall torque 4.1 kg cm (0.402 N m) and no-load
speed 0.16 s / 60 deg (6.54 rad/s) at the output. The datasheet does not split these into
N, k_t and R; we take a 5-ohm winding and a 1:200 train with 60 % efficiency (typical of
a small 3-pole ferrite motor and a 4-stage nylon/metal train), and then k_t = k_e follow
from the two datasheet points: stall tau_s = eta N k_t V / R and no-load
w_0 = V / (k_e N) (with k_t = k_e in SI units, b = 0 at the datasheet points). The rotor's
inertia, reflected through the train (J_m N^2 = 4e-3 kg m^2 with J_m = 1e-7 kg m^2), is
larger than a Brat leg's own and is given to the rigid-body model as armature.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class DCMotorParams:
    supply_voltage: float = field(default=6.0, metadata={"help": "bridge supply (full duty)", "unit": "V"})
    stall_torque: float = field(default=0.402, metadata={"help": "output stall torque at the supply voltage", "unit": "N m"})
    no_load_speed: float = field(default=6.54, metadata={"help": "output no-load speed at the supply voltage", "unit": "rad/s"})
    resistance: float = field(default=5.0, metadata={"help": "winding resistance R (assumed)", "unit": "ohm"})
    gear_ratio: float = field(default=200.0, metadata={"help": "gear train ratio N (assumed)"})
    efficiency: float = field(default=0.6, metadata={"help": "gear train efficiency eta (assumed)"})
    viscous: float = field(default=0.0, metadata={"help": "extra viscous friction b at the joint", "unit": "N m s/rad"})
    rotor_inertia: float = field(default=1.0e-7, metadata={
        "help": "rotor inertia J_m (assumed, a small ferrite motor); the joint sees J_m N^2", "unit": "kg m^2"})

    def validate(self) -> None:
        for key in ("supply_voltage", "stall_torque", "no_load_speed", "resistance", "gear_ratio", "efficiency"):
            if not getattr(self, key) > 0:
                raise ValueError(f"key '{key}' must be positive, got {getattr(self, key)!r}")
        if self.viscous < 0:
            raise ValueError(f"key 'viscous' must be >= 0, got {self.viscous!r}")

    @property
    def armature(self) -> float:
        """The rotor's inertia reflected to the joint, J_m N^2 (Pinocchio's model.armature)."""
        return self.rotor_inertia * self.gear_ratio ** 2

    @property
    def k_e(self) -> float:
        """Back-EMF constant of the motor (V s/rad at the motor shaft), from the no-load speed."""
        return self.supply_voltage / (self.gear_ratio * self.no_load_speed)

    @property
    def k_t(self) -> float:
        """Torque constant (N m/A at the motor shaft), from the stall torque."""
        return self.stall_torque * self.resistance / (self.efficiency * self.gear_ratio * self.supply_voltage)


class DCMotor:
    """Joint torque of ``duty`` (-1..1, sign = direction) at joint velocity ``w``, vectorised."""

    def __init__(self, params: DCMotorParams):
        params.validate()
        self.params = params
        p = params
        self._gain = p.efficiency * p.gear_ratio * p.k_t / p.resistance      # N m per volt
        self._emf = p.gear_ratio * p.k_e                                       # V per rad/s of the joint

    def torque(self, duty: np.ndarray, w: np.ndarray) -> np.ndarray:
        volts = np.clip(duty, -1.0, 1.0) * self.params.supply_voltage
        return self._gain * (volts - self._emf * w) - self.params.viscous * w

    @property
    def full_scale_torque(self) -> float:
        """The stall torque at full duty: the host's torque-to-duty scale (duty = tau / this)."""
        return self._gain * self.params.supply_voltage
