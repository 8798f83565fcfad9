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
            raise ValueError(f"key 'period' must be a positive number of seconds, got {self.period}")
        if not (self.amplitude >= 0.0 and math.isfinite(self.amplitude)):
            raise ValueError(f"key 'amplitude' must be >= 0, got {self.amplitude}")
        if not (self.ground_blend > 0.0 and math.isfinite(self.ground_blend)):
            raise ValueError(f"key 'ground_blend' must be > 0 m, got {self.ground_blend}")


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
        self._legs = PlanarLegs(robot) if PlanarLegs.applies(robot) else None
        if self._legs is not None:
            # alpha* = torso_pitch and x0*' = speed are constants: the constant coefficient of
            # their rows (the base rows are zero, so the product returns them exactly).
            table[:, 0, self._legs.alpha, 0] = params.torso_pitch
            table[:, 1, self._legs.x0, 0] = params.speed
        self._table = table.reshape(knots, 3 * self.n, 4)
        self._knots, self._phase, self._period = knots, params.phase, params.period

    def at(self, t: float) -> ReferenceSample:
        q, v, a = self.sample(np.array([t], dtype=float))
        return ReferenceSample(q[0], v[0], a[0])

    def sample(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every time at once: the cell of each, its local coordinate s, one batched product
        of the cell cubics with (1, s, s^2, s^3) gives [q*; v*; s(x*)]."""
        times = np.asarray(times, dtype=float)
        u = (self._phase + times / self._period) * self._knots
        cell = np.floor(u)
        s = u - cell
        mono = np.empty((len(times), 4, 1))
        mono[:, 0, 0] = 1.0
        mono[:, 1, 0] = s
        mono[:, 2, 0] = s2 = s * s
        mono[:, 3, 0] = s2 * s
        qva = np.matmul(self._table[cell.astype(np.intp) % self._knots], mono)[:, :, 0]
        if self._legs is not None:
            self._base(times, qva)
        n = self.n
        return qva[:, :n], qva[:, n:2 * n], qva[:, 2 * n:]

    def _base(self, times: np.ndarray, qva: np.ndarray) -> None:
        """x0* = speed t, alpha* = torso_pitch (set by the table), y0* = smooth max of the
        legs' down extents; ``qva`` is [q*; v*; s(x*)] a row per time."""
        legs, p, n = self._legs, self.params, self.n
        alpha = p.torso_pitch
        (bl, br), (gl, gr) = legs.beta, legs.gamma
        x = qva.T
        dl, dl_d, dl_dd = legs.down(0, alpha, x[bl], x[gl], x[n + bl], x[n + gl], x[2 * n + bl], x[2 * n + gl])
        dr, dr_d, dr_dd = legs.down(1, alpha, x[br], x[gr], x[n + br], x[n + gr], x[2 * n + br], x[2 * n + gr])
        y0, y0_d, y0_dd = smooth_max(dl, dr, dl_d, dr_d, dl_dd, dr_dd, p.ground_blend)
        qva[:, legs.y0] = y0
        qva[:, n + legs.y0] = y0_d
        qva[:, 2 * n + legs.y0] = y0_dd
        qva[:, legs.x0] = p.speed * times
