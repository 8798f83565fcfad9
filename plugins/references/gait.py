"""Gait-cycle reference (paper section 7): x*(t) and s(x*) of eq. (14) from published angles.

Sagittal hip, knee and ankle angles of typically developing children walking at free speed
(Schwartz, Rozumalski & Trost, J. Biomech. 41 (2008) 1639-1650; data/schwartz2008_gait.csv)
at every 10 % of the cycle are interpolated by a periodic PCHIP (``interpolation = "pchip"``,
_periodic_cubic.py), as the paper does with MATLAB's interp1 'cubic', or by the periodic C2
cubic spline (``"spline"``: no jumps in s(x*) at the knots); v* and s(x*) are the analytic
first and second derivatives of the cubics. The published 100 % row is dropped: the 0 % row stands for it,
which closes the cycle (0 % and 100 % differ by at most 0.3 deg, well inside the
stride-to-stride spread). The right leg runs half a cycle behind the left. On the planar
biped (and on a two-legged robot on the virtual base, by Pinocchio: _floating_legs.py) the
base follows too: alpha* = torso_pitch, y0* puts the lower reference tip on the ground
(_planar_legs.py), and x0* = speed * t, or with ``speed = "auto"`` the walk: x0*' =
-(w f_L' + (1 - w) f_R'), f the tips' forward extents ahead of the torso centre and w the
left leg's share in y0*'s smooth max, so that the stance tip stands still in single support
and the stance is handed over with y0* in double support. x0* is its integral from t = 0:
over whole cycles exact, within a cycle a cubic Hermite table of 4096 intervals (the
integrand's values and slopes at its nodes, the trapezoid rule with its end correction).
"""

from __future__ import annotations

import importlib.resources
import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from biped_adrc.api import Context, Reference, ReferenceSample

from ._floating_legs import FloatingLegs
from ._joint_mapping import resolve
from ._periodic_cubic import INTERPOLATIONS, PeriodicCubic
from ._planar_legs import PlanarLegs, max_share, smooth_max

DATA_FILE = "schwartz2008_gait.csv"
STRIDE_TABLE = 4096          # intervals per cycle of the x0* integral (speed = "auto")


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
    speed: float | Literal["auto"] = field(default=0.0, metadata={
        "help": "forward speed of x0* (0 = stepping in place), or 'auto': x0* that keeps the stance tip "
                "still (the walk); planar biped base only", "unit": "m/s"})
    interpolation: str = field(default="pchip", metadata={
        "help": "'pchip': shape-preserving, C1, the paper's interp1 'cubic'; 'spline': periodic C2 cubic "
                "spline (s(x*) continuous)", "unit": ""})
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
        if self.speed != "auto" and not math.isfinite(self.speed):
            raise ValueError(f"key 'speed' must be a number of m/s or 'auto', got {self.speed}")
        if self.interpolation not in INTERPOLATIONS:
            raise ValueError(f"key 'interpolation' = {self.interpolation!r} is not allowed; allowed: "
                             + ", ".join(map(repr, INTERPOLATIONS)))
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
        self.curve = PeriodicCubic(np.radians(degrees[:, :-1]), params.interpolation)   # drop 100 %: 0 % repeats it
        self.cycle = params.period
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
        self._legs = next((kind(robot) for kind in (PlanarLegs, FloatingLegs) if kind.applies(robot)), None)
        if self._legs is not None:
            # alpha* = torso_pitch and x0*' = speed are constants: the constant coefficient of
            # their rows (the base rows are zero, so the product returns them exactly).
            table[:, 0, self._legs.pitch_index, 0] = params.torso_pitch
            table[:, 1, self._legs.forward_index, 0] = 0.0 if params.speed == "auto" else params.speed
        self._table = table.reshape(knots, 3 * self.n, 4)
        self._knots, self._phase, self._period = knots, params.phase, params.period
        self._walks = self._legs is not None and params.speed == "auto"
        if self._walks:
            self._stride_table()

    def _stride_table(self) -> None:
        """x0*'s integral over one cycle at STRIDE_TABLE + 1 nodes, from x0*' and x0*''."""
        h = self._period / STRIDE_TABLE
        nodes = np.arange(STRIDE_TABLE + 1) * h
        rate, slope = self._stance_rates(*self._legs.motion(self._joint_rows(nodes), self.params.torso_pitch))
        step = 0.5 * h * (rate[1:] + rate[:-1]) + h * h / 12.0 * (slope[:-1] - slope[1:])
        self._stride = np.concatenate(([0.0], np.cumsum(step)))
        self._stride_rate, self._stride_slope, self._stride_h = rate, slope, h
        self.mean_speed = self._stride[-1] / self._period
    def at(self, t: float) -> ReferenceSample:
        q, v, a = self.sample(np.array([t], dtype=float))
        return ReferenceSample(q[0], v[0], a[0])

    def sample(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every time at once: [q*; v*; s(x*)] of the joints, then of the planar base."""
        times = np.asarray(times, dtype=float)
        qva = self._joint_rows(times)
        if self._legs is not None:
            self._base(times, qva)
        n = self.n
        return qva[:, :n], qva[:, n:2 * n], qva[:, 2 * n:]

    def _joint_rows(self, times: np.ndarray) -> np.ndarray:
        """The cell of each time, its local coordinate s, one batched product of the cell
        cubics with (1, s, s^2, s^3): [q*; v*; s(x*)] a row per time."""
        u = (self._phase + times / self._period) * self._knots
        cell = np.floor(u)
        s = u - cell
        mono = np.empty((len(times), 4, 1))
        mono[:, 0, 0] = 1.0
        mono[:, 1, 0] = s
        mono[:, 2, 0] = s2 = s * s
        mono[:, 3, 0] = s2 * s
        return np.matmul(self._table[cell.astype(np.intp) % self._knots], mono)[:, :, 0]

    def _base(self, times: np.ndarray, qva: np.ndarray) -> None:
        """The pitch (torso_pitch, set by the table), the height (the smooth max of the
        legs' down extents) and the forward coordinate (speed t, or with speed = "auto" the
        stance-keeping walk) of the base; ``qva`` is [q*; v*; s(x*)] a row per time."""
        legs, p, n = self._legs, self.params, self.n
        left, right = legs.motion(qva, p.torso_pitch)
        height = smooth_max(left[0], right[0], left[1], right[1], left[2], right[2], p.ground_blend)
        for order in range(3):
            qva[:, order * n + legs.height_index] = height[order]
        if not self._walks:
            qva[:, legs.forward_index] = p.speed * times
            return
        rate, slope = self._stance_rates(left, right)
        qva[:, legs.forward_index] = self._stride_at(times)
        qva[:, n + legs.forward_index] = rate
        qva[:, 2 * n + legs.forward_index] = slope

    def _stance_rates(self, left: tuple, right: tuple) -> tuple[np.ndarray, np.ndarray]:
        """x0*' and x0*'' that keep the stance tip still: -(w f_L' + (1 - w) f_R') and its
        derivative, w the left leg's share in the height's smooth max; ``left``/``right``
        are (down, down', down'', forward', forward'') of each leg."""
        (dl, dl_d, _, fl_d, fl_dd), (dr, dr_d, _, fr_d, fr_dd) = left, right
        w, w_d = max_share(dl, dr, dl_d, dr_d, self.params.ground_blend)
        rate = -(w * fl_d + (1.0 - w) * fr_d)
        slope = -(w * fl_dd + (1.0 - w) * fr_dd + w_d * (fl_d - fr_d))
        return rate, slope

    def _stride_at(self, times: np.ndarray) -> np.ndarray:
        """x0*(t) = the integral of x0*' from 0: whole cycles, then the Hermite table."""
        cycles = np.floor(times / self._period)
        r = (times - cycles * self._period) / self._stride_h
        j = np.minimum(np.floor(r).astype(np.intp), STRIDE_TABLE - 1)
        s, h = r - j, self._stride_h
        s2, s3 = s * s, s * s * s
        y0, y1 = self._stride[j], self._stride[j + 1]
        m0, m1 = self._stride_rate[j] * h, self._stride_rate[j + 1] * h
        return (cycles * self._stride[-1] + (2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * m0
                + (-2 * s3 + 3 * s2) * y1 + (s3 - s2) * m1)
