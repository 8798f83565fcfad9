"""``model = "compliant"`` (default): a spring-damper ground with Coulomb friction.

The paper's switched tip forces F = [F_Lx, F_Ly, F_Rx, F_Ry] (section 2, eq. 2) as a
penalty law at each tip that touches the plane z = h (world z is the paper's y):

    normal      F_n = max(0, k_n (h - z) - c_n z')                      only while z < h
    tangential  F_t = -k_t (p_t - a) - c_t p_t'     a = anchor, set at touchdown
    friction    |F_t| <= mu F_n (F_t is scaled back onto the cone when it exceeds it)

and q'' = ABA(q, q', tau + sum_i J_i^T F_i), J_i the tip's world-aligned Jacobian.

Event handling (see docs/contact.md): the anchors are frozen during one RK4 step and
updated at the step's end; a tip that first penetrates during a step feels the normal
force and a damping-only tangential force at the stages where it is below ground, and is
anchored where it stands at the end of that step. At a step's end a tip whose normal force
would pull (or that is above ground) is released, and an anchor whose spring force lies
outside the friction cone slides so that the spring force sits on the cone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from .base import WORLD, ContactModel, check_nonnegative
from .compliant_native import NativeBuildFailed, NativeCompliantStep

LWA = pin.LOCAL_WORLD_ALIGNED
_joint_jacobians = pin.computeJointJacobians
_frame_placement = pin.updateFramePlacement
_frame_jacobian = pin.getFrameJacobian
_aba = pin.aba
# A free tip is skipped in the RK4 stages of a step if it cannot reach the ground within
# it: height above ground > WATCH_MARGIN + 2 |dz of the last step| + A_MAX dt^2 / 2.
WATCH_MARGIN = 2e-3        # m
A_MAX = 1000.0             # m/s^2, a generous bound on a tip's vertical acceleration
STEPS = ("auto", "python", "native")


@dataclass(frozen=True)
class CompliantParams:
    stiffness: float = field(default=5.0e4, metadata={
        "help": "normal stiffness k_n: 2.2 mm static penetration under the biped's 108 N on one tip", "unit": "N/m"})
    damping: float = field(default=150.0, metadata={
        "help": "normal damping c_n: damping ratio 0.6 of the lightest tip mode (0.30 kg)", "unit": "N s/m"})
    tangential_stiffness: float | None = field(default=None, metadata={
        "help": "tangential anchor stiffness k_t; none = the normal stiffness", "unit": "N/m"})
    tangential_damping: float | None = field(default=None, metadata={
        "help": "tangential damping c_t; none = the normal damping", "unit": "N s/m"})
    friction: float = field(default=0.8, metadata={"help": "Coulomb friction coefficient mu (rubber foot)", "unit": ""})
    ground_height: float = field(default=0.0, metadata={"help": "height h of the ground plane", "unit": "m"})
    step: str = field(default="auto", metadata={
        "help": "'native': the RK4 step as one compiled call (compliant_native.cpp, built on first use and cached; "
                "needs g++ and Eigen's headers); 'python': the same step in Python (compliant.py, the reference); "
                "'auto': native where it can be built, else python (the run's header says which)"})

    def validate(self) -> None:
        if self.step not in STEPS:
            raise ValueError(f"key 'step' = {self.step!r} is not allowed; allowed: " + ", ".join(map(repr, STEPS)))
        check_nonnegative(self, ("stiffness", "damping", "tangential_stiffness", "tangential_damping", "friction"))
        if not self.stiffness > 0:
            raise ValueError(f"key 'stiffness' must be > 0, got {self.stiffness!r}")
        if not math.isfinite(self.ground_height):
            raise ValueError(f"key 'ground_height' must be finite, got {self.ground_height!r}")


def rk4_amplification(z: np.ndarray) -> np.ndarray:
    """|R(z)| of the classical RK4 method, R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24."""
    return np.abs(1 + z * (1 + z * (0.5 + z * (1 / 6 + z / 24))))


def _ground_modes(a_max: float, k: float, c: float) -> np.ndarray:
    """The roots s of s^2 + a c s + a k = 0 for a sweep of a in (0, a_max] (they do not depend on dt)."""
    a = np.linspace(0.01, 1.0, 100) * a_max
    disc = np.sqrt((a * a * c * c - 4.0 * a * k).astype(complex))
    return np.concatenate(((-a * c + disc) / 2, (-a * c - disc) / 2))


def _modes_stable(s: np.ndarray, dt: float) -> bool:
    """Whether every mode s is RK4-stable at step dt (|R(s dt)| <= 1)."""
    return bool((rk4_amplification(s * dt) <= 1.0 + 1e-12).all())


def rk4_stable(a_max: float, k: float, c: float, dt: float) -> bool:
    """Whether s^2 + a c s + a k = 0 is RK4-stable at step dt for every a in (0, a_max]."""
    if not a_max > 0:
        return True
    return _modes_stable(_ground_modes(a_max, k, c), dt)


def rk4_stable_step(a_max: float, k: float, c: float) -> float:
    """Largest dt for which s^2 + a c s + a k = 0 is RK4-stable for every a in (0, a_max]."""
    if not a_max > 0:
        return math.inf
    s = _ground_modes(a_max, k, c)
    # Bisection on dt over [0, 1] s.
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _modes_stable(s, mid) else (lo, mid)
    return lo


class CompliantContact(ContactModel):
    """Penalty ground with touchdown anchors (section 2's switched forces F)."""

    Params = CompliantParams
    name = "compliant"

    def __init__(self, params: CompliantParams, robot):
        super().__init__(params, robot)
        p = params
        self._kn, self._cn = float(p.stiffness), float(p.damping)
        self._kt = float(p.stiffness if p.tangential_stiffness is None else p.tangential_stiffness)
        self._ct = float(p.damping if p.tangential_damping is None else p.tangential_damping)
        self._mu, self._h = float(p.friction), float(p.ground_height)
        self._law = (self._h, self._kn, self._cn, self._kt, self._ct, self._mu)
        self._tips = list(enumerate(self.frames))
        self._F6 = np.zeros(6)                  # spatial force buffer; the angular part stays zero
        self._clear()
        self.step_note = "contact step 'python'"
        if p.step in ("native", "auto"):
            try:
                self.native_step = NativeCompliantStep(self.model, self.frames, self._law)
                self.step_note = "contact step 'native' (compiled)"
            except NativeBuildFailed as exc:
                if p.step == "native":
                    raise
                self.step_note = f"contact step 'python': the compiled one cannot be built here ({exc.reason})"

    def _clear(self) -> None:
        self._anchor: list[tuple[float, float] | None] = [None] * self.k
        self._forces = [0.0] * (3 * self.k)     # (fx, fy, fn) per tip, flat; exactly zero when free
        self._z = [math.inf] * self.k           # tip heights at the end of the last step
        self._dz = [0.0] * self.k               # their change over the last step
        self._watch = self._tips                # tips that may touch during the coming step
        self._dt = math.inf                     # the last step size (inf: watch every tip)
        self._tc0 = None                        # sum J^T F at the state the next step starts from

    # --- ContactModel -------------------------------------------------------------------
    def reset(self, q, v):
        super().reset(q, v)
        self.check_start(q, self._h)
        self._clear()
        self.end_step(q, v, None)
        if self.native_step is not None:
            self.native_step.reset(q, v)

    def max_stable_step(self, q) -> float:
        """Largest RK4 step for which the ground modes at configuration q are stable.

        Linearised about a loaded tip, the contact adds s^2 + a c s + a k = 0 for each
        eigenvalue a of J M^-1 J^T (the inverse of a tip's effective mass; exact when k and
        c are the same in all directions, taken with the larger of each otherwise); RK4 is
        stable while |R(s dt)| <= 1 for every such mode (omega dt < 2.8 undamped).
        """
        return rk4_stable_step(self._largest_inverse_mass(q), max(self._kn, self._kt), max(self._cn, self._ct))

    def stable_at(self, q, dt: float) -> bool:
        """Whether RK4 with step dt keeps every ground mode at q stable: one evaluation of
        |R(s dt)| instead of the bisection of max_stable_step."""
        return rk4_stable(self._largest_inverse_mass(q), max(self._kn, self._kt), max(self._cn, self._ct), dt)

    def _largest_inverse_mass(self, q) -> float:
        """The largest eigenvalue of J M^-1 J^T over the tips at q."""
        m, d = self.model, self.data
        pin.computeJointJacobians(m, d, q)
        J = np.vstack([pin.getFrameJacobian(m, d, f, LWA)[:3] for f in self.frames])
        Minv = pin.computeMinverse(m, d, q)
        Minv = np.triu(Minv) + np.triu(Minv, 1).T
        return float(np.linalg.eigvalsh(J @ Minv @ J.T).max())

    def begin_step(self, q, v, tau, dt):
        if dt != self._dt:
            self._dt = dt
            self._update_watch()
        return v

    def _reach(self) -> float:
        """How far above the ground a free tip must be watched in a step (WATCH_MARGIN)."""
        return WATCH_MARGIN + 0.5 * A_MAX * self._dt * self._dt

    def _update_watch(self) -> None:
        reach = self._reach()
        h, z, dz, anchors = self._h, self._z, self._dz, self._anchor
        self._watch = [(i, f) for i, f in self._tips
                       if anchors[i] is not None or z[i] - h < reach + 2.0 * abs(dz[i])]

    def first_acceleration(self, q, v, tau):
        tc = self._tc0
        return _aba(self.model, self.data, q, v, tau if tc is None else tau + tc, WORLD)

    def acceleration(self, q, v, tau):
        """ABA under tau + sum_i J_i^T F_i, F_i the force law (module docstring) at (q, v)
        with the frozen anchors, over the watched tips. Written flat: it runs three times
        per RK4 step."""
        m, d = self.model, self.data
        watch = self._watch
        if not watch:
            return _aba(m, d, q, v, tau, WORLD)
        F6 = self._F6
        h, kn, cn, kt, ct, mu = self._law
        anchors = self._anchor
        _joint_jacobians(m, d, q)
        tc = None
        for i, f in watch:
            p = _frame_placement(m, d, f).translation.tolist()
            pen = h - p[2]
            if pen <= 0.0:
                continue
            J = _frame_jacobian(m, d, f, LWA)
            w = J.dot(v).tolist()
            fn = kn * pen - cn * w[2]
            if fn <= 0.0:
                continue
            a = anchors[i]
            if a is None:
                fx, fy = -ct * w[0], -ct * w[1]
            else:
                fx = -kt * (p[0] - a[0]) - ct * w[0]
                fy = -kt * (p[1] - a[1]) - ct * w[1]
            # The cone and J^T F are written out here and again in end_step: this runs at
            # every RK4 stage for every loaded tip, where a shared function's call costs more.
            lim = mu * fn
            ft2 = fx * fx + fy * fy
            if ft2 > lim * lim:
                s = lim / math.sqrt(ft2)
                fx, fy = fx * s, fy * s
            F6[0] = fx
            F6[1] = fy
            F6[2] = fn
            g = F6.dot(J)
            tc = g if tc is None else tc + g
        return _aba(m, d, q, v, tau if tc is None else tau + tc, WORLD)

    def end_step(self, q, v, tau):
        """One exact pass at the step's end state: touchdown anchors, lift-off releases and
        slipping anchors, then the forces (reported, and reused by the next first stage)."""
        m, d, F6 = self.model, self.data, self._F6
        h, kn, cn, kt, ct, mu = self._law
        anchors, z, dz = self._anchor, self._z, self._dz
        positions = self._tip_positions
        forces = [0.0] * (3 * self.k)
        watch = []                                      # _update_watch(), done in this pass
        reach = self._reach()
        tc = None
        _joint_jacobians(m, d, q)
        for tip in self._tips:
            i, f = tip
            p = _frame_placement(m, d, f).translation.tolist()
            positions[i] = p
            zi = p[2]
            dz[i] = dzi = 0.0 if z[i] == math.inf else zi - z[i]
            z[i] = zi
            pen = h - zi
            near = zi - h < reach + 2.0 * abs(dzi)
            if pen <= 0.0:
                anchors[i] = None                       # above ground: free
                if near:
                    watch.append(tip)
                continue
            J = _frame_jacobian(m, d, f, LWA)
            w = J.dot(v).tolist()
            fn = kn * pen - cn * w[2]
            if fn <= 0.0:
                anchors[i] = None                       # lift-off: the ground would pull
                if near:
                    watch.append(tip)
                continue
            watch.append(tip)                           # anchored: watched
            a = anchors[i]
            if a is None:
                anchors[i] = a = (p[0], p[1])           # touchdown: anchor where the tip stands
            dx, dy = p[0] - a[0], p[1] - a[1]
            stretch = math.hypot(dx, dy)
            if kt > 0.0 and stretch * kt > mu * fn:      # slipping: spring force onto the cone
                s = mu * fn / (kt * stretch)
                dx, dy = dx * s, dy * s
                anchors[i] = (p[0] - dx, p[1] - dy)
            fx = -kt * dx - ct * w[0]
            fy = -kt * dy - ct * w[1]
            lim = mu * fn
            ft2 = fx * fx + fy * fy
            if ft2 > lim * lim:
                s = lim / math.sqrt(ft2)
                fx, fy = fx * s, fy * s
            F6[0] = fx
            F6[1] = fy
            F6[2] = fn
            g = F6.dot(J)
            tc = g if tc is None else tc + g
            forces[3 * i:3 * i + 3] = (fx, fy, fn)
        self._tc0 = tc
        self._forces = forces
        self._watch = watch

    def _current_forces(self) -> list[float]:
        return self._forces if self.native_step is None else self.native_step.forces()

    @property
    def tip_forces(self) -> np.ndarray:
        if self.native_step is not None:
            return self.native_step.force_array()
        return np.array(self._forces).reshape(self.k, 3)

    @property
    def in_contact(self) -> np.ndarray:
        return np.array(self._current_forces()[2::3]) != 0.0     # a loaded tip has fn > 0

    @property
    def tip_positions(self) -> np.ndarray:
        if self.native_step is not None:
            return self.native_step.position_array()
        return self._tip_positions.copy()

    @property
    def anchors(self) -> list[tuple[float, float] | None]:
        """Tangential anchor (x, y) of each tip, None while the tip is free."""
        return list(self._anchor) if self.native_step is None else self.native_step.anchors()
