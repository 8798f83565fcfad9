"""Robot model: a Pinocchio Model/Data pair built from a URDF (paper section 2, eq. 1-4).

Coordinates are kept in the robot's *declared* order (for the planar biped
q = [x0, y0, alpha, beta_L, beta_R, gamma_L, gamma_R]); Pinocchio's depth-first joint
order is an internal detail handled by a fixed permutation. Every algorithm call below is
one Pinocchio call: CRBA for M(q), RNEA (a = 0) for the bias forces, ABA for forward
dynamics, frame kinematics for the leg tips.
"""

from __future__ import annotations

import functools
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..core.errors import ModelError
from ..core.stderr_capture import stderr_captured

ERD_PREFIX = "example-robot-data:"
DEFAULT_URDF = "urdf/planar_biped.urdf"
# The 6-DoF virtual base a robot that declares none floats on (Robot.floating): the root
# link's position, then Z-Y-X Euler angles about the moving axes.
VIRTUAL_BASE = (("base_x", "PX"), ("base_y", "PY"), ("base_z", "PZ"),
                ("base_yaw", "RZ"), ("base_pitch", "RY"), ("base_roll", "RX"))
TIP_WORDS = ("foot", "sole")        # body frames that are tips, when the URDF does not say


@dataclass(frozen=True)
class RobotDescription:
    """What the framework needs to know beyond the kinematic tree (read from the URDF)."""

    coordinates: tuple[str, ...]   # declared order of the generalised coordinates
    base: tuple[str, ...]          # un-actuated base coordinates (empty when supported)
    joints: tuple[str, ...]        # physically actuated joints
    tips: tuple[str, ...]          # contact frames (leg tips / feet)


def scenario_robot(table: dict, base_dir: Path | None = None) -> "Robot":
    """The whole robot of a scenario's [robot] table: its URDF, floating on the virtual base
    when ``torso = "free"`` (the default) and the URDF declares no base of its own."""
    robot = Robot.from_urdf(table.get("urdf", DEFAULT_URDF), base_dir)
    return robot.floating() if table.get("torso", "free") == "free" else robot


def resolve_urdf(spec: str, base_dir: Path | None = None) -> Path:
    """Find a URDF: a path (absolute, next to the scenario, in the working directory, or
    one of the package's own ``urdf/`` files), or ``example-robot-data:NAME``."""
    if spec.startswith(ERD_PREFIX):
        return _erd_urdf(spec[len(ERD_PREFIX):])
    p = Path(spec)
    candidates = [p] if p.is_absolute() else [
        *( [base_dir / p] if base_dir else [] ), Path.cwd() / p, _package_urdf_dir() / p.name]
    for c in candidates:
        if c.is_file():
            return c
    folders = dict.fromkeys(str(c.parent) for c in candidates)        # each once, in order
    raise ModelError(f"{spec}: URDF file not found (looked in {', '.join(folders)})")


def _package_urdf_dir() -> Path:
    import importlib.resources as ir
    return Path(str(ir.files("biped_adrc.urdf")))


def _erd_share() -> Path:
    import sysconfig
    roots = {Path(sysconfig.get_paths()[k]) for k in ("purelib", "platlib")}
    for root in roots:
        for share in (root / "cmeel.prefix" / "share" / "example-robot-data",
                      root.parent.parent.parent / "share" / "example-robot-data"):
            if (share / "robots").is_dir():
                return share
    raise ModelError("example-robot-data: package share folder not found; install it with 'pip install example-robot-data'")


def _erd_urdf(name: str) -> Path:
    share = _erd_share() / "robots"
    found = sorted(share.glob(f"{name}_description/robots/{name}.urdf")) or sorted(share.glob(f"*/robots/{name}.urdf"))
    if not found:
        names = sorted(p.stem for p in share.glob("*/robots/*.urdf"))
        raise ModelError(f"example-robot-data:{name}: no such robot; installed: {', '.join(names)}")
    return found[0]


def _read_description(path: Path, model: pin.Model) -> RobotDescription:
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise ModelError(f"{path}: malformed URDF ({exc})") from None
    node = root.find("biped_adrc")
    joint_names = [model.names[j] for j in range(1, model.njoints)]
    if node is None:
        tips = tuple(f.name for f in model.frames
                     if f.type == pin.FrameType.BODY and any(w in f.name.lower() for w in TIP_WORDS))
        return RobotDescription(tuple(joint_names), (), tuple(joint_names), tips)
    def words(key: str) -> tuple[str, ...]:
        return tuple(node.get(key, "").split())
    desc = RobotDescription(words("coordinates") or tuple(joint_names), words("base"), words("joints"), words("tips"))
    if sorted(desc.coordinates) != sorted(joint_names):
        raise ModelError(f"{path}: <biped_adrc coordinates> lists {list(desc.coordinates)}, but the joints are {joint_names}")
    return desc


@functools.lru_cache(maxsize=32)
def _parsed(path: str, mtime_ns: int, size: int) -> tuple[pin.Model, RobotDescription]:
    """A URDF file's model and description, parsed once per version of the file and process
    (a sweep's worker builds many robots from one file); every Robot gets a copy."""
    try:
        ET.parse(path)
    except ET.ParseError as exc:
        raise ModelError(f"{path}: malformed URDF ({exc})") from None
    with stderr_captured() as said:
        try:
            model = pin.buildModelFromUrdf(path)
        except Exception as exc:  # pinocchio raises plain RuntimeError/ValueError
            model, error = None, str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    if model is None:
        detail = " ".join(said()[:1]).strip() or error
        raise ModelError(f"{path}: cannot be loaded as URDF ({detail})")
    return model, _read_description(Path(path), model)


class Robot:
    """A rigid-body model with its own ``pin.Data``; plant and controller each own one.

    Only robots whose every joint has one coordinate (revolute/prismatic, nq == nv) are
    handled: the observers treat each coordinate as a second-order chain (eq. 5).
    """

    def __init__(self, model: pin.Model, description: RobotDescription, source: str):
        if model.nq != model.nv:
            raise ModelError(f"{source}: joints with nq != nv (free-flyer or continuous) are not supported; "
                             "use torso = \"supported\" for a floating-base robot")
        self.model = model
        self.data = model.createData()
        self.source = source
        self.description = description
        self.names = tuple(description.coordinates)
        self.n = model.nq
        idx = {model.names[j]: model.joints[j].idx_q for j in range(1, model.njoints)}
        self._perm = np.array([idx[c] for c in self.names])    # declared -> pinocchio
        self._inv_perm = np.argsort(self._perm)                # pinocchio -> declared
        self._identity = bool(np.all(self._perm == np.arange(self.n)))
        # Flat index of element (i, j), declared order, in the upper triangle CRBA and
        # computeMinverse fill: symmetrising and permuting become one gather.
        lo, hi = np.minimum.outer(self._perm, self._perm), np.maximum.outer(self._perm, self._perm)
        self._sym_index = lo * self.n + hi
        self.base_index = np.array([self.names.index(c) for c in description.base if c in self.names], dtype=int)
        self.joint_index = np.array([self.names.index(c) for c in description.joints if c in self.names], dtype=int)
        missing = [t for t in description.tips if not model.existFrame(t)]
        if missing:
            raise ModelError(f"{source}: tip frames {missing} not in the model")
        self.tip_names = tuple(description.tips)
        self.tip_frames = [model.getFrameId(t) for t in self.tip_names]
        self.gravity = np.array(model.gravity.linear)
        self._v = np.zeros(self.n)           # tip_kinematics' default velocity

    # --- construction -----------------------------------------------------------------
    @classmethod
    def from_urdf(cls, spec: str, base_dir: Path | None = None, supported: bool = False,
                  q_lock: np.ndarray | None = None) -> "Robot":
        """Load ``spec`` (see :func:`resolve_urdf`). ``supported`` holds the torso by a
        virtual gantry: the base coordinates are locked at ``q_lock`` (declared order)."""
        path = resolve_urdf(spec, base_dir)
        stat = path.stat()
        model, desc = _parsed(str(path), stat.st_mtime_ns, stat.st_size)
        robot = cls(model.copy(), desc, spec)
        if supported and len(robot.base_index):
            robot = robot.locked(robot.description.base, q_lock)
        return robot

    def floating(self) -> "Robot":
        """This robot with its root link free on the virtual base VIRTUAL_BASE (three
        prismatic, then three revolute coordinates, as the planar biped's x0, y0, alpha), or
        the robot itself when it declares a base of its own."""
        if len(self.description.base):
            return self
        base, parent = pin.Model(), 0
        for name, axis in VIRTUAL_BASE:
            parent = base.addJoint(parent, getattr(pin, f"JointModel{axis}")(), pin.SE3.Identity(), name)
        mount = base.addJointFrame(parent)
        model = pin.appendModel(base, self.model, mount, pin.SE3.Identity())
        names = tuple(name for name, _ in VIRTUAL_BASE)
        d = self.description
        return Robot(model, RobotDescription(names + d.coordinates, names, d.joints, d.tips), self.source)

    def locked(self, names: tuple[str, ...], q_decl: np.ndarray | None = None) -> "Robot":
        """A reduced robot with the named coordinates held fixed (the supported torso)."""
        q_decl = np.zeros(self.n) if q_decl is None else np.asarray(q_decl, float)
        ids = [self.model.getJointId(nm) for nm in names]
        reduced = pin.buildReducedModel(self.model, ids, self.to_pin(q_decl))
        desc = RobotDescription(tuple(c for c in self.names if c not in names), (),
                                self.description.joints, self.description.tips)
        return Robot(reduced, desc, self.source)

    def set_armature(self, value) -> None:
        """Rotor inertia reflected to each joint coordinate (one value, or one per joint in
        declared joint order); enters M(q) in CRBA and ABA."""
        joints = self.joint_index
        vals = np.broadcast_to(np.asarray(value, dtype=float), (len(joints),))
        if not np.all(np.isfinite(vals)) or np.any(vals < 0):
            raise ModelError(f"{self.source}: armature must be finite and >= 0, got {np.asarray(value).tolist()}")
        arm = np.array(self.model.armature)
        arm[self._perm[joints]] = vals
        self.model.armature = arm
        self.data = self.model.createData()

    # --- ordering ---------------------------------------------------------------------
    def to_pin(self, x: np.ndarray) -> np.ndarray:
        if self._identity:
            return x
        return np.asarray(x)[self._inv_perm]

    def from_pin(self, x: np.ndarray) -> np.ndarray:
        return x if self._identity else x[self._perm]

    # --- dynamics (eq. 1-4) -------------------------------------------------------------
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q) by CRBA (Pinocchio fills the upper triangle; symmetrised here)."""
        # to_pin(q) written out: this runs every control tick, where the call costs.
        qp = q if self._identity else np.asarray(q)[self._inv_perm]
        return pin.crba(self.model, self.data, qp).ravel()[self._sym_index]

    def mass_matrix_inverse(self, q: np.ndarray) -> np.ndarray:
        """M(q)^-1 by Pinocchio's ABA-based computeMinverse (upper triangle, symmetrised)."""
        return pin.computeMinverse(self.model, self.data, self.to_pin(q)).ravel()[self._sym_index]

    def bias(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Coriolis, centrifugal and gravity forces: RNEA with zero acceleration."""
        return self.from_pin(pin.rnea(self.model, self.data, self.to_pin(q), self.to_pin(v), np.zeros(self.n)))

    def gravity_forces(self, q: np.ndarray) -> np.ndarray:
        return self.from_pin(pin.computeGeneralizedGravity(self.model, self.data, self.to_pin(q)))

    def forward_dynamics(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """q'' = M^-1 (tau - b) by ABA; contact forces enter through ``tau`` (J^T F)."""
        return self.from_pin(pin.aba(self.model, self.data, self.to_pin(q), self.to_pin(v), self.to_pin(tau)))

    # --- leg tips ----------------------------------------------------------------------
    def tip_kinematics(self, q: np.ndarray, v: np.ndarray | None = None):
        """World positions (k, 3), linear velocities (k, 3) and Jacobians (k, 3, n) of the
        tips, in declared coordinate order. One kinematics pass serves all three."""
        qp = self.to_pin(q)
        pin.computeJointJacobians(self.model, self.data, qp)
        pin.updateFramePlacements(self.model, self.data)
        k = len(self.tip_frames)
        pos = np.empty((k, 3))
        jac = np.empty((k, 3, self.n))
        for i, f in enumerate(self.tip_frames):
            pos[i] = self.data.oMf[f].translation
            J = pin.getFrameJacobian(self.model, self.data, f, pin.LOCAL_WORLD_ALIGNED)[:3]
            jac[i] = J if self._identity else J[:, self._perm]
        vel = jac @ (self._v if v is None else v)
        return pos, vel, jac

    def tip_bias_accelerations(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """(k, 3) J'(q, v) v of the tips: their world linear acceleration when q'' = 0."""
        qp, vp = self.to_pin(q), self.to_pin(v)
        pin.forwardKinematics(self.model, self.data, qp, vp, np.zeros(self.n))
        return np.array([pin.getFrameClassicalAcceleration(self.model, self.data, f, pin.LOCAL_WORLD_ALIGNED).linear
                         for f in self.tip_frames])

    def tip_positions(self, q: np.ndarray) -> np.ndarray:
        pin.framesForwardKinematics(self.model, self.data, self.to_pin(q))
        return np.array([self.data.oMf[f].translation for f in self.tip_frames])

    def energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """Kinetic plus potential energy (for conservation checks)."""
        qp, vp = self.to_pin(q), self.to_pin(v)
        return float(pin.computeKineticEnergy(self.model, self.data, qp, vp)
                     + pin.computePotentialEnergy(self.model, self.data, qp))

    def total_mass(self) -> float:
        return float(sum(i.mass for i in self.model.inertias))
