"""The Poincare return map of a walking scenario, by full simulation (Westervelt, Grizzle &
Koditschek 2003, section VI; Hurmuzlu & Moskowitz 1986).

The section is mid-stance: the stance leg's phase theta crossing the middle of the step. A
point of it is the posture and its rates with the stance leg called the left one,

    x = (alpha, beta_st, beta_sw, gamma_st, gamma_sw, and their rates)   (10 numbers),

the base following from the stance foot held at the origin; on the section alpha follows from
the others (theta = alpha - beta_st + gamma_st / 2 is the middle of the step), so the section
has nine coordinates z, x without alpha. P(x) starts the scenario's robot
(its plant, observer, controller, floor) there and returns the next crossing, one step later,
interpolated between the ticks that bracket it. The fixed point is found by walking from the
designed orbit; the map's 9 x 9 Jacobian there by least squares over one-step simulations from
perturbed points of the section. The orbit is exponentially stable when every eigenvalue lies
inside the unit circle.

A simulated walk is sampled: the floor catches a foot at the end of the physics step it lands
in and the controller sees the touchdown at its next tick, so successive crossings of a settled
walk scatter (by about 0.01 rad/s at planar-walk-rigid's 0.2-ms physics step; reported). The
fixed point is the mean of the settled walk's last crossings, and the perturbations (0.01 rad,
0.05 rad/s) are spread over all nine coordinates at once (random signs, a fixed seed), so that
the fit averages the scatter out instead of dividing it by one small difference.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..core.errors import UserError
from ..run.runner import run_scenario
from ..run.scenario import Scenario, build
from .gait import VirtualConstraints
from .stance import PinnedStance

STEPS_TO_SETTLE = 30          # steps walked from the designed orbit to find the fixed point
AVERAGED = 10                 # of which the last are averaged into it
PERTURBATION = np.array([0.01] * 4 + [0.05] * 5)   # of z: rad, rad/s
SAMPLES = 36                  # perturbed one-step simulations of the fit


class NoOrbit(UserError):
    """The scenario does not walk from the designed orbit."""


@dataclass
class ReturnMap:
    fixed_point: np.ndarray       # (10,) section state x*
    residual: float               # max |P(x*) - x*|
    scatter: float                # max |x_k - x*| over the settled walk's last crossings
    jacobian: np.ndarray          # (9, 9) dP/dz at z*, within the section
    eigenvalues: np.ndarray       # of the Jacobian, largest modulus first
    step_time: float              # s between crossings at the fixed point
    simulations: int

    @property
    def stable(self) -> bool:
        return bool(np.max(np.abs(self.eigenvalues)) < 1.0)


class Section:
    """The mid-stance section of a scenario's hzd reference (the scenario file or shipped name
    ``path`` with ``overrides``), and runs of the scenario from it."""

    def __init__(self, path: str | None, overrides: dict | None = None):
        self.path, self.overrides = path, dict(overrides or {})
        scenario = self.scenario = Scenario.load(path, self.overrides)
        exp = build(scenario)
        reference = exp.reference
        if not hasattr(reference, "constraints"):
            raise UserError(f"{scenario.source}: 'gait check' needs a scenario with reference.name = \"hzd\"")
        self.vc: VirtualConstraints = reference.constraints
        self.pinned: PinnedStance = reference.pinned
        gait = reference.gait
        self.theta = 0.5 * (gait.theta_plus + gait.theta_minus)
        self.period = scenario.control_period
        self.step_time = reference.orbit.step_time
        out = self.vc.outputs[0]
        self.angles = np.array([self.vc.torso, *out])       # alpha, then the outputs' order
        self.simulations = 0
        start = reference.orbit.at(0.5 * self.step_time)
        self.designed = self.point(*start, 0)

    def point(self, q: np.ndarray, v: np.ndarray, stance: int) -> np.ndarray:
        """x of a state with leg ``stance`` on the ground."""
        if stance:
            q, v = self.vc.relabel(q), self.vc.relabel(v)
        return np.concatenate([q[self.angles], v[self.angles]])

    def on_section(self, z: np.ndarray) -> np.ndarray:
        """x of the section's coordinates z: alpha such that theta is the middle of the step."""
        c = self.vc.c[0][self.angles]              # theta's weights of (alpha, the outputs)
        alpha = (self.theta - c[1:] @ z[:4]) / c[0]
        return np.concatenate([[alpha], z])

    def state(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) of section point x: the left foot at the origin and still."""
        n = self.pinned.robot.n
        q, v = np.zeros(n), np.zeros(n)
        q[self.angles], v[self.angles] = x[:5], x[5:]
        return self.pinned.hold_foot(q, v, 0)

    def walk(self, x: np.ndarray, steps: int) -> list[tuple[float, np.ndarray]]:
        """The crossings (time, x) of ``steps`` steps walked from x (fewer if it falls)."""
        q0, v0 = self.state(x)
        overrides = {"robot.q0": q0.tolist(), "robot.v0": v0.tolist(), "robot.initial": "paper",
                     "reference.stance": "L", "duration": (steps + 0.6) * self.step_time}
        run = run_scenario(Scenario.load(self.path, {**self.overrides, **overrides}), None, None)
        self.simulations += 1
        return self.crossings(run.log)[:steps]

    def crossings(self, log) -> list[tuple[float, np.ndarray]]:
        """Each upward crossing of theta through the middle of the step by the loaded leg, from a
        quarter step on (a run started at the section does not count its start)."""
        t, q, v, F = log["t"], log["q_true"], log["v_true"], log["tip_forces"][:, :, 2]
        tips = self.vc.tips
        stance = (F[:, tips[1]] > F[:, tips[0]]).astype(int)
        theta = np.array([self.vc.phase(qi, s) for qi, s in zip(q, stance)])
        out = []
        for i in range(1, len(t)):
            if (t[i] > 0.25 * self.step_time and stance[i] == stance[i - 1] and theta[i - 1] < self.theta <= theta[i]
                    and np.isfinite(theta[i])):
                w = (self.theta - theta[i - 1]) / (theta[i] - theta[i - 1])
                x0, x1 = self.point(q[i - 1], v[i - 1], stance[i]), self.point(q[i], v[i], stance[i])
                out.append((float(t[i - 1] + w * (t[i] - t[i - 1])), (1 - w) * x0 + w * x1))
        return out

    def next(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        """P(x) and the time it takes: the crossing one step on."""
        found = self.walk(x, 1)
        if not found:
            raise NoOrbit(f"{self.scenario.source}: the robot started at the section did not reach it again "
                          "(it fell or stopped)")
        return found[0]


def return_map(path: str | None, overrides: dict | None = None,
               progress: Callable[[str, float], None] | None = None) -> ReturnMap:
    """The fixed point of the mid-stance return map of a scenario (Section) and its linearisation."""
    section = Section(path, overrides)
    scenario = section.scenario
    say = progress or (lambda what, done: None)
    say("walking to the fixed point", 0.0)
    walked = section.walk(section.designed, STEPS_TO_SETTLE)
    if len(walked) < STEPS_TO_SETTLE:
        raise NoOrbit(f"{scenario.source}: the robot fell after {len(walked)} of {STEPS_TO_SETTLE} steps "
                      "from the designed orbit: no periodic orbit to check")
    settled = np.array([x for _, x in walked[-AVERAGED:]])
    x = settled.mean(axis=0)
    scatter = float(np.max(np.abs(settled - x)))
    step_time, image = section.next(x)
    residual = float(np.max(np.abs(image - x)))
    rng = np.random.default_rng(0)
    dz, dp = [], []
    for i in range(SAMPLES):
        say(f"linearising: perturbed step {i + 1} of {SAMPLES}", (i + 1) / (SAMPLES + 1))
        e = rng.choice([-1.0, 1.0], 9) * PERTURBATION
        dz.append(e)
        dp.append(section.next(section.on_section(x[1:] + e))[1][1:] - image[1:])
    J = np.linalg.lstsq(np.array(dz), np.array(dp), rcond=None)[0].T
    eigenvalues = np.linalg.eigvals(J)
    eigenvalues = eigenvalues[np.argsort(-np.abs(eigenvalues))]
    say("done", 1.0)
    return ReturnMap(x, residual, scatter, J, eigenvalues, step_time, section.simulations)


def describe(result: ReturnMap) -> str:
    """The check's verdict, a few lines."""
    largest = float(np.abs(result.eigenvalues[0]))
    lines = [f"fixed point of the mid-stance return map: |P(x*) - x*| = {result.residual:.2e}, the settled walk's "
             f"crossings within {result.scatter:.2e} of it; step time {result.step_time:.3f} s "
             f"({result.simulations} simulations)",
             "eigenvalues of dP/dz (largest first): " + ", ".join(_complex(z) for z in result.eigenvalues),
             f"largest |eigenvalue| = {largest:.3f}: " + ("the orbit is exponentially stable" if result.stable
                                                         else "the orbit is NOT exponentially stable")]
    return "\n".join(lines)


def _complex(z: complex) -> str:
    if abs(z.imag) < 1e-9:
        return f"{z.real:.3f}"
    return f"{z.real:.3f}{'+' if z.imag >= 0 else '-'}{abs(z.imag):.3f}j"


