"""A periodic walking gait as hybrid-zero-dynamics virtual constraints (Westervelt, Grizzle &
Koditschek 2003; Chevallereau et al. 2003, RABBIT), and its gait file.

The four actuated joints follow Bezier polynomials of the phase

    theta = c . q = alpha - beta_st + gamma_st / 2,

the angle of the line from the hip to the stance foot behind the vertical (exact for equal
thigh and shank), which grows monotonically through a step. The outputs, in stance-relative
order (stance hip, swing hip, stance knee, swing knee), are

    y = h(q) = q_o - h_d(theta),   h_d(theta) = b(s),  s = (theta - theta+) / (theta- - theta+),

zero on the gait. The legs swap roles at every touchdown (the relabelling of the impact map),
so one step's constraints serve both legs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core import toml
from ..core.errors import ConfigError
from ..model.robot import Robot
from . import bezier

OUTPUTS = ("stance hip", "swing hip", "stance knee", "swing knee")
SWAP = np.array([1, 0, 3, 2])       # the outputs' order after the legs swap roles
# The planar biped's legs as (hip, knee, tip) and its torso angle: what a gait file names.
LEGS = (("beta_L", "gamma_L", "tip_L"), ("beta_R", "gamma_R", "tip_R"))
TORSO = "alpha"
PHASE = (1.0, -1.0, 0.5)            # theta's weights of the torso, stance hip and stance knee angles


@dataclass(frozen=True)
class Orbit:
    """The designed periodic orbit, as found (design.py) and checked (poincare.py)."""

    speed_mps: float = 0.0
    step_length_m: float = 0.0
    step_time_s: float = 0.0
    theta_dot_plus: float = 0.0      # phase rate just after touchdown, rad/s
    theta_dot_minus: float = 0.0     # just before
    zero_dynamics_slope: float = 0.0   # the restricted Poincare map's slope delta^2 phi (< 1: stable)
    max_torque: float = 0.0          # N m along the orbit
    friction_needed: float = 0.0     # the stance foot's largest |F_x| / F_z
    cost_of_transport: float = 0.0   # integral |u . q_a'| dt / (m g step length)


@dataclass(frozen=True)
class Gait:
    """Bezier coefficients ``alpha`` (4 outputs x (M + 1)) on [theta+, theta-], and its orbit."""

    alpha: tuple[tuple[float, ...], ...]
    theta_plus: float
    theta_minus: float
    urdf: str = "urdf/planar_biped.urdf"
    orbit: Orbit = field(default_factory=Orbit)

    @property
    def coefficients(self) -> np.ndarray:
        return np.array(self.alpha, dtype=float)

    @property
    def degree(self) -> int:
        return len(self.alpha[0]) - 1

    def s_of(self, theta: float) -> float:
        return (theta - self.theta_plus) / (self.theta_minus - self.theta_plus)

    def desired(self, theta: float, clip: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(h_d, dh_d/dtheta, d2h_d/dtheta2) at ``theta``; ``clip`` holds the ends beyond the
        step (s outside [0, 1]: the values of the end, zero slope)."""
        s = self.s_of(theta)
        if clip and not 0.0 <= s <= 1.0:
            value, _, _ = bezier.evaluate(self.coefficients, min(max(s, 0.0), 1.0))
            return value, np.zeros(4), np.zeros(4)
        value, d1, d2 = bezier.evaluate(self.coefficients, s)
        scale = 1.0 / (self.theta_minus - self.theta_plus)
        return value, d1 * scale, d2 * scale * scale

    # --- the gait file -----------------------------------------------------------------
    @classmethod
    def load(cls, path) -> "Gait":
        where = str(path)
        table = toml.read(path, "gait file")
        g = table.get("gait")
        if not isinstance(g, dict):
            raise ConfigError("no [gait] table: not a gait file (make one with 'biped-adrc gait design')", where)
        try:
            rows = g["outputs"]
            alpha = tuple(tuple(float(x) for x in rows[name.replace(" ", "_")]) for name in OUTPUTS)
            theta_plus, theta_minus = float(g["theta_plus"]), float(g["theta_minus"])
        except KeyError as exc:
            raise ConfigError(f"[gait] needs key {exc.args[0]!r}", where) from None
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"[gait]: {exc}", where) from None
        if len({len(r) for r in alpha}) != 1 or len(alpha[0]) < 3:
            raise ConfigError("[gait.outputs]: the four outputs need as many Bezier coefficients, at least 3", where)
        if not all(math.isfinite(x) for r in alpha for x in r) or not theta_minus > theta_plus:
            raise ConfigError(f"[gait]: coefficients must be finite and theta_minus > theta_plus "
                              f"(got {theta_plus:g}, {theta_minus:g})", where)
        known = {f for f in Orbit.__dataclass_fields__}
        orbit = Orbit(**{k: float(v) for k, v in g.get("orbit", {}).items() if k in known})
        return cls(alpha, theta_plus, theta_minus, str(g.get("urdf", cls.urdf)), orbit)

    def dumps(self, header: str = "") -> str:
        lines = [f"# {line}" if line else "#" for line in header.splitlines()]
        lines += ["[gait]", f'urdf = "{self.urdf}"', f"theta_plus = {self.theta_plus!r}",
                  f"theta_minus = {self.theta_minus!r}", "", "[gait.outputs]   # Bezier coefficients, s = 0 .. 1"]
        for name, row in zip(OUTPUTS, self.alpha):
            lines.append(f"{name.replace(' ', '_')} = [{', '.join(repr(float(x)) for x in row)}]")
        lines += ["", "[gait.orbit]"]
        for key in Orbit.__dataclass_fields__:
            lines.append(f"{key} = {float(getattr(self.orbit, key))!r}")
        return "\n".join(lines) + "\n"

    def save(self, path, header: str = "") -> None:
        Path(path).write_text(self.dumps(header))


def shipped_gaits() -> list[str]:
    return sorted(p.stem for p in _gait_dir().glob("*.toml"))


def _gait_dir() -> Path:
    return Path(__file__).resolve().parent.parent / "run" / "scenarios" / "gaits"


def resolve_gait(spec: str, base_dir: Path | None = None) -> Path:
    """A gait file: a path (absolute, next to the scenario, in the working directory) or the
    name of a shipped gait (``planar_walk``)."""
    p = Path(spec)
    candidates = [p] if p.is_absolute() else [*([base_dir / p] if base_dir else []), Path.cwd() / p]
    candidates.append(_gait_dir() / f"{p.name.removesuffix('.toml')}.toml")
    for c in candidates:
        if c.is_file():
            return c
    raise ConfigError(f"gait '{spec}' not found: give a gait file (biped-adrc gait design --out FILE) "
                      f"or a shipped gait ({', '.join(shipped_gaits()) or 'none'})")


class VirtualConstraints:
    """h(q) of ``gait`` on ``robot`` for either stance leg (0: L, 1: R), with its Jacobian."""

    def __init__(self, gait: Gait, robot: Robot):
        self.gait = gait
        self.robot = robot
        names = robot.names
        try:
            idx = [[names.index(j) for j in leg[:2]] for leg in LEGS]
            torso = names.index(TORSO)
        except ValueError:
            raise ConfigError(f"the gait needs the planar biped's coordinates {TORSO}, "
                              f"{', '.join(j for leg in LEGS for j in leg[:2])}; the robot has {', '.join(names)}") from None
        self.tips = [robot.tip_names.index(leg[2]) for leg in LEGS]
        # Declared indices of (stance hip, swing hip, stance knee, swing knee) for each stance leg.
        self.outputs = [np.array([idx[st][0], idx[1 - st][0], idx[st][1], idx[1 - st][1]]) for st in (0, 1)]
        self.c = []
        for st in (0, 1):
            c = np.zeros(robot.n)
            c[torso], c[idx[st][0]], c[idx[st][1]] = PHASE
            self.c.append(c)
        self.torso = torso

    def phase(self, q: np.ndarray, stance: int) -> float:
        return float(self.c[stance] @ q)

    def evaluate(self, q: np.ndarray, v: np.ndarray, stance: int, clip: bool = True):
        """(y, y', H, H' v) at (q, v): y = h(q), y' = H v, y'' = H q'' + H' v."""
        c, out = self.c[stance], self.outputs[stance]
        theta, theta_dot = float(c @ q), float(c @ v)
        hd, dhd, ddhd = self.gait.desired(theta, clip)
        H = -np.outer(dhd, c)
        H[np.arange(4), out] += 1.0
        return q[out] - hd, v[out] - dhd * theta_dot, H, -ddhd * theta_dot * theta_dot

    def relabel(self, x: np.ndarray) -> np.ndarray:
        """q or v with the legs' coordinates swapped (the impact map's relabelling)."""
        y = np.array(x, dtype=float)
        a, b = self.outputs[0], self.outputs[1]
        y[a] = x[b]
        return y
