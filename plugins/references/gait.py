"""Gait-cycle reference (paper section 7): x*(t) and s(x*) of eq. (14) from published angles.

Sagittal hip, knee and ankle angles of typically developing children walking at free speed
(Schwartz, Rozumalski & Trost, J. Biomech. 41 (2008) 1639-1650; data/schwartz2008_gait.csv)
at every 10 % of the cycle are interpolated by a periodic PCHIP (see _pchip.py), as the
paper does with MATLAB's interp1 'cubic'; v* and s(x*) are the analytic first and second
derivatives of the cubics. The published 100 % row is dropped: the 0 % row stands for it,
which closes the cycle (0 % and 100 % differ by at most 0.3 deg, well inside the
stride-to-stride spread). The right leg runs half a cycle behind the left. On the planar
biped the base follows too: x0* = speed * t, alpha* = torso_pitch and y0* puts the lower
reference tip on the ground (_planar_legs.py).
"""

from __future__ import annotations

import importlib.resources
import math
from dataclasses import dataclass, field

import numpy as np

from biped_adrc.context import Context
from biped_adrc.reference import Reference
from biped_adrc.types import ReferenceSample

from ._joint_mapping import resolve
from ._pchip import PeriodicPchip
from ._planar_legs import PlanarLegs, smooth_max

DATA_FILE = "schwartz2008_gait.csv"


def gait_table() -> tuple[np.ndarray, np.ndarray]:
    """(percent of cycle (11,), angles in degrees (3, 11): hip flexion, knee flexion,
    ankle dorsiflexion) as published, 100 % row included."""
    text = (importlib.resources.files("biped_adrc.plugins.references") / "data" / DATA_FILE).read_text()
    rows = [line for line in text.splitlines() if line and not line.startswith("#")]
    values = np.array([[float(x) for x in line.split(",")] for line in rows[1:]])
    return values[:, 0], values[:, 1:].T


@dataclass(frozen=True)
class GaitParams:
    period: float = field(default=1.0, metadata={"help": "duration of one gait cycle", "unit": "s"})
    amplitude: float = field(default=1.0, metadata={
        "help": "scale of the joint excursions about their cycle mean (1 = as published)", "unit": ""})
    phase: float = field(default=0.0, metadata={
        "help": "fraction of the cycle of the left leg at t = 0; the right leg is half a cycle later",
        "unit": "cycle"})
    speed: float = field(default=0.0, metadata={
        "help": "forward speed of x0* (0 = stepping in place); planar biped base only", "unit": "m/s"})
    torso_pitch: float = field(default=0.0, metadata={
        "help": "alpha*, torso angle to the vertical, positive leaning forward; planar biped base only",
        "unit": "rad"})
    ground_blend: float = field(default=0.02, metadata={
        "help": "half-width of the smooth max that picks the lower tip for y0* (lifts it <= 3/16 of this)",
        "unit": "m"})
    mapping: tuple[str, ...] = field(default=(), metadata={
        "help": 'robot joints to signals, "COORD=signal:sign" (signal hip_L, hip_R, knee_L, knee_R, '
                'ankle_L, ankle_R); empty = the default of a known robot', "unit": ""})

    def validate(self):
        if not (self.period > 0.0 and math.isfinite(self.period)):
            raise ValueError(f"period = {self.period} must be a positive number of seconds")
        if not (self.amplitude >= 0.0 and math.isfinite(self.amplitude)):
            raise ValueError(f"amplitude = {self.amplitude} must be >= 0")
        if not (self.ground_blend > 0.0 and math.isfinite(self.ground_blend)):
            raise ValueError(f"ground_blend = {self.ground_blend} must be > 0 m")


class GaitReference(Reference):
    """A periodic walking cycle for every coordinate, with analytic v* and s(x*) (eq. 14)."""

    Params = GaitParams

    def __init__(self, params: GaitParams, context: Context):
        super().__init__(params, context)
        robot = context.nominal
        self.n = robot.n
        _, degrees = gait_table()
        self.curve = PeriodicPchip(np.radians(degrees[:, :-1]))    # drop 100 %: 0 % repeats it
        jm = resolve(robot, params.mapping, "gait")
        knots = self.curve.knots
        # The right leg runs half a cycle behind: whole intervals on the 10 % grid, so every
        # coordinate shares the local coordinate s and one product evaluates them all.
        poly = self.curve.cell_polynomials(jm.kind, np.where(jm.leg == 1, -(knots // 2), 0))
        # q = sign * (mean + amplitude * (y - mean)) with phase = phase0 + t / period, so
        # d/dt = (1 / period) d/dphase.
        gain = jm.sign * params.amplitude
        table = np.zeros((knots, 3, self.n, 4))
        for order in range(3):
            table[:, order, jm.index] = gain[:, None] * poly[:, order] / params.period ** order
        table[:, 0, jm.index, 0] += jm.sign * self.curve.mean[jm.kind] * (1.0 - params.amplitude)
        self._table = table.reshape(knots, 3 * self.n, 4)
        self._legs = PlanarLegs(robot) if PlanarLegs.applies(robot) else None

    def at(self, t: float) -> ReferenceSample:
        p = self.params
        u = (p.phase + t / p.period) * self.curve.knots
        cell = math.floor(u)
        s = u - cell
        qva = (self._table[cell % self.curve.knots] @ np.array((1.0, s, s * s, s * s * s))).reshape(3, self.n)
        if self._legs is not None:
            self._base(t, qva)
        return ReferenceSample(qva[0], qva[1], qva[2])

    def _base(self, t: float, qva: np.ndarray) -> None:
        """x0* = speed t, alpha* = torso_pitch, y0* = smooth max of the legs' down extents."""
        legs, p = self._legs, self.params
        alpha = p.torso_pitch
        (bl, br), (gl, gr) = legs.beta, legs.gamma
        q, v, a = qva.tolist()                       # Python floats: cheaper scalar arithmetic
        _, dl, _, dl_d, _, dl_dd = legs.extents(0, alpha, q[bl], q[gl], (0.0, v[bl], v[gl]), (0.0, a[bl], a[gl]))
        _, dr, _, dr_d, _, dr_dd = legs.extents(1, alpha, q[br], q[gr], (0.0, v[br], v[gr]), (0.0, a[br], a[gr]))
        qva[:, legs.y0] = smooth_max(dl, dr, dl_d, dr_d, dl_dd, dr_dd, p.ground_blend)
        qva[:, legs.x0] = p.speed * t, p.speed, 0.0
        qva[:, legs.alpha] = alpha, 0.0, 0.0
