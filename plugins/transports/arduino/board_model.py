"""The simulated Brat as an Arduino board sees it: potentiometer counts out, PWM duty and
direction in, through the DC-motor model. Shared by the Python board emulator and the
simavr harness, so both boards drive the same plant the same way."""

from __future__ import annotations

import numpy as np

from biped_adrc.model.actuators.dc_motor import DCMotor  # beyond the API: the motors the duties drive
from biped_adrc.model.plant import Plant  # beyond the API: a board drives every actuated coordinate

from .calibration import Calibration


class BoardPlant:
    """Couples a Plant whose every coordinate is a motor-driven joint (a supported torso)
    to six potentiometers and six PWM/direction outputs."""

    def __init__(self, plant: Plant, calibration: Calibration, motor: DCMotor, physics_dt: float = 0.001):
        if len(plant.actuated) != plant.robot.n:
            raise ValueError("the board drives every coordinate: use a supported-torso robot")
        self.plant = plant
        self.calibration = calibration
        self.motor = motor
        self.physics_dt = physics_dt
        self.duty = np.zeros(plant.robot.n)

    def adc_counts(self) -> np.ndarray:
        """What the six ADC channels read now (integers 0..1023)."""
        return self.calibration.to_counts(self.plant.q)

    def step(self, duty: np.ndarray, dt: float) -> None:
        """Hold ``duty`` (-1..1 each, sign = direction) for ``dt`` seconds of plant time.
        The motor torque follows the joint velocity (back-EMF) at every physics step."""
        self.duty = np.clip(np.asarray(duty, dtype=float), -1.0, 1.0)
        steps = max(1, int(round(dt / self.physics_dt)))
        h = dt / steps
        for _ in range(steps):
            self.plant.step(self.motor.torque(self.duty, self.plant.v), h, h)
