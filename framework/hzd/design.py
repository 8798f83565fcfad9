"""A periodic walking gait for the planar biped: the virtual constraints' Bezier coefficients
found by nonlinear programming (scipy's SLSQP) on the closed-form orbit of the hybrid zero
dynamics (orbit.py), in the manner of Westervelt, Grizzle & Koditschek (2003), section V.

Hybrid invariance holds by construction, not by a constraint: the first coefficients follow
from the last ones (alpha_0 is alpha_M relabelled; alpha_1 points the post-impact velocity
along the constraint surface), so every candidate's orbit exists wherever its zero dynamics
reach the end of the step. The decision variables are theta- and alpha_2 .. alpha_M; the
program minimises the integral of |u|^2 dt per metre subject to:

- the step length and the speed asked (the swing foot at the ground that far ahead, in
  the step time the orbit gives);
- the swing foot above a clearance profile, the knees not hyperextended;
- the stance foot's force: normal at least a share of the weight, within the friction cone,
  the touchdown impulse too, and the released foot moving up;
- the torque limit, and an exponentially stable zero dynamics (slope delta^2 phi < 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy import optimize

from ..core.errors import UserError
from . import bezier
from .gait import SWAP, Gait, Orbit
from .orbit import NODES, OrbitSolution, periodic_orbit, trapezoid
from .stance import PinnedStance


class Infeasible(UserError):
    """No gait meets the design's constraints from its starting guess."""


@dataclass(frozen=True)
class DesignSpec:
    speed: float = field(default=0.5, metadata={"help": "average forward speed", "unit": "m/s"})
    step_length: float = field(default=0.4, metadata={"help": "distance from foot to foot at touchdown", "unit": "m"})
    degree: int = field(default=5, metadata={"help": "degree M of the Bezier polynomials", "unit": ""})
    torque_limit: float = field(default=150.0, metadata={"help": "largest joint torque along the gait", "unit": "N m"})
    friction: float = field(default=0.6, metadata={"help": "friction coefficient the stance foot may use", "unit": ""})
    clearance: float = field(default=0.05, metadata={"help": "swing foot height at mid-step at least", "unit": "m"})
    normal_share: float = field(default=0.3, metadata={"help": "stance normal force at least this share of the weight", "unit": ""})
    max_slope: float = field(default=0.9, metadata={"help": "largest slope delta^2 phi of the zero dynamics' return map", "unit": ""})
    iterations: int = field(default=150, metadata={"help": "SLSQP iterations at most", "unit": ""})

    def validate(self) -> None:
        for key in ("speed", "step_length", "torque_limit", "friction", "clearance"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value > 0):
                raise UserError(f"--{key.replace('_', '-')} must be a number > 0, got {value!r}")
        if not 3 <= self.degree <= 9:
            raise UserError(f"--degree must be 3 .. 9, got {self.degree}")
        if self.iterations < 1:
            raise UserError(f"--iterations must be at least 1, got {self.iterations}")
        if not 0 < self.max_slope < 1:
            raise UserError(f"max_slope must be in (0, 1), got {self.max_slope!r}")


def invariant_gait(model: PinnedStance, theta_minus: float, free: np.ndarray) -> Gait | None:
    """The hybrid-invariant gait whose coefficients 2 .. M are ``free`` (4 x (M - 1)), or None
    when the relabelled end posture does not start the step behind it (theta+ < theta-)."""
    vc = model.vc
    degree = free.shape[1] + 1
    alpha = np.zeros((4, degree + 1))
    alpha[:, 2:] = free
    alpha[:, 0] = alpha[SWAP, degree]
    alpha[:, 1] = alpha[:, 0]
    q_minus = model.on_gait(Gait(_rows(alpha), theta_minus - 1.0, theta_minus), theta_minus)[0]
    theta_plus = vc.phase(vc.relabel(q_minus), 0)
    if not theta_plus < theta_minus - 1e-3:
        return None
    gait = Gait(_rows(alpha), theta_plus, theta_minus)
    q_minus, dq_minus, _ = model.on_gait(gait, theta_minus)
    v_plus = vc.relabel(model.impact(q_minus, dq_minus, 1)[0])
    rate = vc.phase(v_plus, 0)
    if abs(rate) < 1e-9:
        return None
    alpha[:, 1] = alpha[:, 0] + v_plus[vc.outputs[0]] / rate * (theta_minus - theta_plus) / degree
    return Gait(_rows(alpha), theta_plus, theta_minus)


def _rows(alpha: np.ndarray) -> tuple[tuple[float, ...], ...]:
    return tuple(tuple(float(x) for x in row) for row in alpha)


def initial_guess(spec: DesignSpec) -> np.ndarray:
    """x0: a symmetric step of the asked length, stance knee slightly bent, swing knee
    flexed at mid-step, torso leaning 0.05 rad, fitted by Bezier coefficients (the leg's
    length from the planar biped's 0.5-m thigh and shank; a guess only)."""
    half = math.asin(min(0.9, spec.step_length / 2 / (2 * 0.5 * math.cos(0.075))))
    s = np.linspace(0.0, 1.0, 41)
    theta = -half + 2 * half * s
    lean, knee = 0.05, 0.15
    swing_knee = knee + 0.8 * np.sin(np.pi * s)
    curves = np.array([lean + knee / 2 - theta, lean + swing_knee / 2 + (-half + 2 * half * s),
                       np.full_like(s, knee), swing_knee])
    B = np.array([bezier.basis(si, spec.degree) for si in s])
    alpha = np.linalg.lstsq(B, curves.T, rcond=None)[0].T
    return np.concatenate([[half], alpha[:, 2:].ravel()])


@dataclass
class Candidate:
    gait: Gait | None
    orbit: OrbitSolution | None
    cost: float
    equality: np.ndarray
    inequality: np.ndarray


class GaitDesign:
    """The nonlinear program of the module docstring, for ``spec`` on the pinned ``model``."""

    def __init__(self, model: PinnedStance, spec: DesignSpec):
        spec.validate()
        self.model, self.spec = model, spec
        self.weight = model.robot.total_mass() * abs(model.robot.gravity[2])
        self._cache: dict[bytes, Candidate] = {}
        self.evaluations = self.iterations = 0

    def gait_of(self, x: np.ndarray) -> Gait | None:
        return invariant_gait(self.model, float(x[0]), np.asarray(x[1:]).reshape(4, self.spec.degree - 1))

    def candidate(self, x: np.ndarray) -> Candidate:
        key = np.asarray(x, dtype=float).tobytes()
        if key not in self._cache:
            if len(self._cache) > 256:
                self._cache.clear()
            self._cache[key] = self._evaluate(np.asarray(x, dtype=float))
        return self._cache[key]

    def _evaluate(self, x: np.ndarray) -> Candidate:
        self.evaluations += 1
        spec, mg = self.spec, self.weight
        n_eq, n_in = 3, self._n_inequality()
        gait = self.gait_of(x)
        if gait is None:
            return Candidate(None, None, 1e3, np.full(n_eq, 10.0), np.full(n_in, -1.0))
        o = periodic_orbit(self.model, gait)
        zeta = o.zeta
        safe = np.maximum(zeta, 1e-4)        # finite where a candidate's phase rate would stop
        rate = np.sqrt(2 * safe)
        step_time = trapezoid(1 / rate, o.theta)           # dt = dtheta / theta'
        effort = trapezoid((o.u ** 2).sum(1) / rate, o.theta)
        cost = effort / max(spec.step_length, 1e-3) / (mg * mg)
        s = (o.theta - gait.theta_plus) / (gait.theta_minus - gait.theta_plus)
        inner = slice(2, -2)
        vc = self.model.vc
        knees = o.q[:, vc.outputs[0][2:]]
        eq = np.array([o.swing[-1, 1] / 0.01, (o.swing[-1, 0] - spec.step_length) / 0.01,
                       (step_time - spec.step_length / spec.speed) / 0.05])
        mu = spec.friction
        Fx, Fz = o.force[:, 0] / mg, o.force[:, 1] / mg
        Ix, Iz = o.impulse / (mg * 0.05)
        ineq = np.concatenate([
            (zeta - 0.02) / 0.1,
            (o.swing[inner, 1] - spec.clearance * 4 * s[inner] * (1 - s[inner])) / 0.01,
            Fz - spec.normal_share, mu * Fz - Fx, mu * Fz + Fx,
            ((spec.torque_limit - np.abs(o.u)) / spec.torque_limit).ravel(),
            knees.ravel() / 0.05,
            [Iz, mu * Iz - Ix, mu * Iz + Ix, o.release_vz / 0.05, (spec.max_slope - o.slope) / 0.1],
        ])
        return Candidate(gait, o, cost, eq, ineq)

    def _n_inequality(self) -> int:
        n = NODES + 1              # the rows of _evaluate's inequalities, for a candidate without an orbit
        return n + (n - 4) + 3 * n + 4 * n + 2 * n + 5

    def solve(self, x0: np.ndarray | None = None, progress: Callable[[int, float, float], None] | None = None):
        """(gait with its Orbit, OrbitSolution): the optimum from ``x0`` (initial_guess); an
        Infeasible error when SLSQP ends away from the constraints."""
        x0 = initial_guess(self.spec) if x0 is None else np.asarray(x0, dtype=float)

        def jac(fn):
            def grad(x):
                f0 = fn(x)
                step = 1e-6
                cols = []
                for i in range(len(x)):
                    xp = x.copy()
                    xp[i] += step
                    cols.append((fn(xp) - f0) / step)
                return np.array(cols).T
            return grad

        cost = lambda x: self.candidate(x).cost
        eq = lambda x: self.candidate(x).equality
        ineq = lambda x: self.candidate(x).inequality

        def callback(x):
            self.iterations += 1
            c = self.candidate(x)
            if progress is not None:
                progress(self.iterations, c.cost, _violation(c))

        result = optimize.minimize(
            cost, x0, jac=lambda x: jac(lambda y: np.array([cost(y)]))(x)[0], method="SLSQP",
            constraints=[{"type": "eq", "fun": eq, "jac": jac(eq)}, {"type": "ineq", "fun": ineq, "jac": jac(ineq)}],
            options={"maxiter": self.spec.iterations, "ftol": 1e-7}, callback=callback)
        best = self.candidate(result.x)
        violation = _violation(best)
        if best.gait is None or violation > 1e-3 or not best.orbit.exists:
            raise Infeasible(f"no gait at {self.spec.speed:g} m/s with {self.spec.step_length:g}-m steps meets the "
                             f"constraints (worst violation {violation:.3g} after {self.iterations} iterations; "
                             f"try a slower speed, a shorter step or a higher --torque-limit)")
        return self.finish(best), best.orbit

    def finish(self, c: Candidate) -> Gait:
        o, mg = c.orbit, self.weight
        theta_dot = o.theta_dot
        orbit = Orbit(speed_mps=o.step_length / o.step_time, step_length_m=o.step_length, step_time_s=o.step_time,
                      theta_dot_plus=float(theta_dot[0]), theta_dot_minus=float(theta_dot[-1]),
                      zero_dynamics_slope=float(o.slope), max_torque=float(np.abs(o.u).max()),
                      friction_needed=float(np.max(np.abs(o.force[:, 0]) / o.force[:, 1])),
                      cost_of_transport=o.work / (mg * o.step_length))
        g = c.gait
        return Gait(g.alpha, g.theta_plus, g.theta_minus, g.urdf, orbit)


def _violation(c: Candidate) -> float:
    return float(max(np.max(np.abs(c.equality), initial=0.0), np.max(-c.inequality, initial=0.0)))
