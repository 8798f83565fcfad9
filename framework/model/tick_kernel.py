"""The compiled tick: a linear observer and eq. (13)'s stacked law in one call a period.

tick_kernel.cpp runs what core/tick.py's tick does for an observer and a law that declare
their linear forms (core/linear_forms.py) with g = M(y)^-1 (all coordinates driven) and the
element-wise saturation: the observer's product, M(y) by CRBA, its inverse, eq. (13), the
clip and g u. It keeps every figure to the bit: the same CRBA (Pinocchio's, LOCAL, as
``pin.crba``), and the products and inverse of numpy's own OpenBLAS (``cblas_dgemv``,
``dgesv``: what numpy's ``dot`` and ``linalg.inv`` call), handed over as function pointers
(tests/test_tick_kernel.py compares whole runs). Where it cannot be built or numpy's BLAS is
not found, the tick runs in Python, with the same numbers.
"""

from __future__ import annotations

import ctypes
import functools
import glob
from pathlib import Path

import numpy as np

from ..core.linear_forms import LinearObserverForm, StackedLawForm
from .native_build import BuildFailed, compile_library
from .robot import Robot

SOURCE = Path(__file__).with_name("tick_kernel.cpp")
_V = ctypes.c_void_p
_library: ctypes.CDLL | None = None
_blas: tuple[int, int] | None = None


class KernelUnavailable(Exception):
    """The compiled tick cannot run here; the message says why."""


def numpy_blas() -> tuple[int, int]:
    """Addresses of cblas_dgemv and dgesv in numpy's own OpenBLAS (the scipy-openblas wheel
    numpy ships, 64-bit integers)."""
    global _blas
    if _blas is None:
        found = sorted(glob.glob(str(Path(np.__file__).parent.parent / "numpy.libs" / "libscipy_openblas64_*.so")))
        if not found:
            raise KernelUnavailable("numpy's own OpenBLAS (numpy.libs/libscipy_openblas64_*) not found")
        lib = ctypes.CDLL(found[0])
        try:
            _blas = (ctypes.cast(lib.scipy_cblas_dgemv64_, _V).value, ctypes.cast(lib.scipy_dgesv_64_, _V).value)
        except AttributeError:
            raise KernelUnavailable(f"{Path(found[0]).name} has no scipy_cblas_dgemv64_ / scipy_dgesv_64_") from None
    return _blas


def library() -> ctypes.CDLL:
    global _library
    if _library is None:
        try:
            lib = ctypes.CDLL(str(compile_library(SOURCE, "tick", "the compiled control tick")))
        except BuildFailed as exc:
            raise KernelUnavailable(str(exc)) from None
        lib.tk_new.restype = _V
        lib.tk_new.argtypes = [ctypes.c_char_p, ctypes.c_int, _V, _V, ctypes.c_int, ctypes.c_int, _V, _V, ctypes.c_int,
                               ctypes.c_int, ctypes.c_int, ctypes.c_int, _V, _V, _V, _V, _V]
        lib.tk_tick.argtypes = [_V] * 9
        lib.tk_tick.restype = ctypes.c_int
        lib.tk_free.argtypes = [_V]
        _library = lib
    return _library


class TickKernel:
    """One compiled tick on ``robot`` for the two forms: write y into ``y`` and x*_s into
    ``ref``, call ``run()``; ``x``, ``g``, ``g_inv``, ``u_cmd``, ``u`` and ``gu`` then hold
    the tick's values (the arrays are reused: copy what is kept), and the observer's buffer
    its new state."""

    def __init__(self, robot: Robot, observer: LinearObserverForm, law: StackedLawForm, limit: np.ndarray):
        lib = library()
        gemv, gesv = numpy_blas()
        self.observer_form = observer
        n, m = robot.n, law.E.shape[0]
        self.y, self.ref = np.zeros(n), np.zeros(3 * n)
        self.x, self.g, self.g_inv = np.zeros(observer.states), np.zeros((n, n)), np.zeros((n, m))
        self.u_cmd, self.u, self.gu = np.zeros(m), np.zeros(m), np.zeros(n)
        sym = np.ascontiguousarray(robot._sym_index, dtype=np.int64)
        to_pin = np.ascontiguousarray(robot._inv_perm, dtype=np.int64)
        M, E = np.ascontiguousarray(observer.matrix, dtype=float), np.ascontiguousarray(law.E, dtype=float)
        upper = np.ascontiguousarray(limit, dtype=float)
        lower = -upper
        w = observer.buffer
        self._keep = (sym, to_pin, M, E, lower, upper, w, lib)      # the compiled side points into these
        self._handle = lib.tk_new(robot.model.saveToString().encode(), n, sym.ctypes.data, to_pin.ctypes.data,
                                  M.shape[0], M.shape[1], M.ctypes.data, w.ctypes.data,
                                  -1 if observer.y_prev is None else observer.y_prev.start, observer.y.start,
                                  observer.gu.start, m, E.ctypes.data, lower.ctypes.data, upper.ctypes.data, gemv, gesv)
        if not self._handle:
            raise KernelUnavailable("the compiled tick could not load the robot model")
        self.run = functools.partial(lib.tk_tick, self._handle,
                                     *(a.ctypes.data for a in (self.y, self.ref, self.x, self.g, self.g_inv,
                                                               self.u_cmd, self.u, self.gu)))

    def __del__(self):
        handle = getattr(self, "_handle", None)
        if handle:
            self._keep[-1].tk_free(handle)
            self._handle = None
