"""``[contact] step = "native"``: the compliant ground's RK4 step as one compiled call.

compliant_native.cpp is CompliantContact (compliant.py) and Plant.step's RK4 (plant.py) written
against Pinocchio's C++ API: the same force law, touchdown/lift-off/slip events, watched tips
and stage arithmetic, so that a physics step costs one call instead of ~40 Python calls into
Pinocchio (tests/test_contact.py checks that the two agree step by step). The model crosses
over by Pinocchio's own serialisation, so both sides integrate the same model.

Built on first use (native_build.py), once per version of the source and of Pinocchio. The Python implementation stays the reference; the
default, ``step = "auto"``, is this one where it can be built and the Python one elsewhere.
"""

from __future__ import annotations

import ctypes
import functools
from pathlib import Path

import numpy as np
import pinocchio as pin

from ...core.errors import UserError
from ..native_build import BuildFailed, ToolchainMissing, compile_library

SOURCE = Path(__file__).with_name("compliant_native.cpp")

_D = ctypes.POINTER(ctypes.c_double)
_I = ctypes.POINTER(ctypes.c_int)
_library: ctypes.CDLL | None = None


class NativeBuildFailed(UserError):
    """The native step cannot be built here; ``reason`` says why in a few words."""

    def __init__(self, reason: str):
        super().__init__(f"[contact] step = 'native': {reason}")
        self.reason = reason


class NativeToolchainMissing(NativeBuildFailed):
    """No C++ compiler, or no Eigen or Pinocchio headers, for the native step."""


def build(out: Path | None = None) -> Path:
    """The shared library, compiled if missing or stale (~1 min, once per version)."""
    try:
        return compile_library(SOURCE, "compliant", "the native contact step", out)
    except ToolchainMissing as exc:
        raise NativeToolchainMissing(str(exc)) from None
    except BuildFailed as exc:
        raise NativeBuildFailed(str(exc)) from None


def library() -> ctypes.CDLL:
    global _library
    if _library is None:
        lib = ctypes.CDLL(str(build()))
        lib.ground_new.restype = ctypes.c_void_p
        lib.ground_new.argtypes = [ctypes.c_char_p, _I, ctypes.c_int, _D, _D, _D]
        lib.ground_free.argtypes = [ctypes.c_void_p]
        lib.ground_reset.argtypes = [ctypes.c_void_p, _D, _D]
        lib.ground_bind.argtypes = [ctypes.c_void_p, _D, _D, _D]
        lib.ground_schedule.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_int]
        lib.ground_step.restype = ctypes.c_int
        lib.ground_step.argtypes = [ctypes.c_void_p]
        lib.ground_anchors.argtypes = [ctypes.c_void_p, _D]
        lib.ground_heights.argtypes = [ctypes.c_void_p, _I, _D, ctypes.c_int, _D]
        _library = lib
    return _library


class NativeCompliantStep:
    """One compliant ground in C++: ``bind`` the plant's q, v and tau buffers (Pinocchio order,
    float64, contiguous) and ``schedule`` the sub-steps; ``step`` then integrates them in place.
    The tips' forces and positions at the end of the last step are kept in this object's arrays
    by the compiled side."""

    def __init__(self, model: pin.Model, frames: list[int], law: tuple[float, ...]):
        self._lib = library()
        self._args = (model, list(frames), tuple(law))
        k = len(frames)
        self.k = k
        self._forces, self._positions = np.zeros((k, 3)), np.full((k, 3), np.nan)
        self._handle = self._lib.ground_new(model.saveToString().encode(), (ctypes.c_int * k)(*frames), k,
                                            (ctypes.c_double * 6)(*law), self._forces.ctypes.data_as(_D),
                                            self._positions.ctypes.data_as(_D))
        if not self._handle:
            raise UserError("the native contact step could not load the robot model")
        self._anchors = np.zeros(3 * k)
        self._step = functools.partial(self._lib.ground_step, self._handle)

    def bind(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> None:
        for a in (q, v, tau):
            if a.dtype != np.float64 or not a.flags.c_contiguous:
                raise ValueError("the native step needs contiguous float64 buffers")
        self._keep = (q, v, tau)                       # the compiled side points into these
        self._lib.ground_bind(self._handle, *(a.ctypes.data_as(_D) for a in (q, v, tau)))

    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        """Forget every event and classify the state (q, v) (CompliantContact.reset)."""
        q, v = (np.ascontiguousarray(a, dtype=float) for a in (q, v))
        self._lib.ground_reset(self._handle, q.ctypes.data_as(_D), v.ctypes.data_as(_D))

    def schedule(self, h: float, nsub: int) -> None:
        """Each step from now on is ``nsub`` RK4 sub-steps of ``h``."""
        self._lib.ground_schedule(self._handle, h, nsub)

    def step(self) -> bool:
        """One step as scheduled with the bound tau held; False if v is not finite."""
        done = self._step()
        if done < 0:
            raise RuntimeError("the native step was not bound to a plant's buffers or given a schedule")
        return done == 1

    def forces(self) -> list[float]:
        """(fx, fy, fn) per tip at the end of the last step, flat."""
        return self._forces.ravel().tolist()

    def force_array(self) -> np.ndarray:
        """The same as a (k, 3) array (a new one)."""
        return self._forces.copy()

    def position_array(self) -> np.ndarray:
        """(k, 3) world positions of the tips at the end of the last step (a new array)."""
        return self._positions.copy()

    def watch_points(self, joints: np.ndarray, offsets: np.ndarray) -> None:
        """Points whose world heights ``heights`` gives: ``offsets`` (count, 3) in the frames of
        ``joints`` (count,) (fall.FallWatch's watched points)."""
        self._points = (np.ascontiguousarray(joints, dtype=np.intc), np.ascontiguousarray(offsets, dtype=float),
                        np.empty(len(joints)))
        joints, offsets, out = self._points
        self._heights = functools.partial(self._lib.ground_heights, self._handle, joints.ctypes.data_as(_I),
                                          offsets.ctypes.data_as(_D), len(joints), out.ctypes.data_as(_D))

    def heights(self) -> list[float]:
        """The watched points' world heights at the end of the last step, from the joint
        placements that step ended with: no kinematics call (FallWatch.points_z's figures)."""
        self._heights()
        return self._points[2].tolist()

    def anchors(self) -> list[tuple[float, float] | None]:
        self._lib.ground_anchors(self._handle, self._anchors.ctypes.data_as(_D))
        a = self._anchors.reshape(self.k, 3)
        return [(float(x), float(y)) if has else None for has, x, y in a]

    def __reduce__(self):
        """Pickled as what builds it (an emulator's process rebuilds its plant, then resets it)."""
        return type(self), self._args

    def __del__(self):
        handle = getattr(self, "_handle", None)
        if handle:
            self._lib.ground_free(handle)
            self._handle = None
