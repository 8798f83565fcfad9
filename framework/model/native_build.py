"""Compiling a C++ source against the installed ``pin`` wheel, once per version.

The compiled contact step (contact/compliant_native.cpp) and the compiled tick
(tick_kernel.cpp) are built with the C++ compiler against the headers and libraries of the
installed ``pin`` wheel (and Eigen's headers: the ``cmeel-eigen`` wheel, or Debian's
libeigen3-dev), into ``$XDG_CACHE_HOME/biped-adrc/native/`` (``~/.cache/...``, build_cache.py),
one folder per version of the source and of Pinocchio.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pinocchio as pin

from ..core.build_cache import build_dir, build_lock

# The compile definitions Pinocchio's CMake package exports to its users (pinocchioTargets.cmake).
DEFINES = ["BOOST_MPL_LIMIT_LIST_SIZE=30", "BOOST_MPL_LIMIT_VECTOR_SIZE=30", "BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
           "BOOST_FUSION_INVOKE_MAX_ARITY=12", "PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION"]
PACKAGES = "g++ (Debian/Ubuntu), and Eigen's headers: pip install cmeel-eigen (or Debian libeigen3-dev)"


class BuildFailed(Exception):
    """The source does not compile here; the message says why in a line."""


class ToolchainMissing(BuildFailed):
    """No C++ compiler, or no Eigen or Pinocchio headers."""


def _prefix() -> Path:
    """The install prefix of the pin wheel: .../cmeel.prefix (include/, lib/)."""
    return Path(pin.__file__).resolve().parents[4]


def _eigen_include(prefix: Path) -> Path:
    for candidate in (prefix / "include" / "eigen3", Path("/usr/include/eigen3")):
        if (candidate / "Eigen" / "Core").is_file():
            return candidate
    raise ToolchainMissing(f"Eigen's headers not found; install {PACKAGES}")


def compile_library(source: Path, name: str, what: str, out: Path | None = None) -> Path:
    """``source`` compiled to ``name``.so if missing or stale (~1 min, once per version);
    ``what`` names it in the one line printed while it builds."""
    compiler = shutil.which("g++") or shutil.which("c++")
    if compiler is None:
        raise ToolchainMissing(f"no C++ compiler found; install {PACKAGES}")
    prefix = _prefix()
    if not (prefix / "include" / "pinocchio" / "multibody.hpp").is_file():
        raise ToolchainMissing(f"Pinocchio's headers not found under {prefix}")
    eigen = _eigen_include(prefix)
    out = out or build_dir("native", name, (source.read_bytes(), pin.__version__.encode(), str(prefix).encode()))
    lib = out / f"{source.stem}.so"
    if lib.is_file():
        return lib
    with build_lock(out):
        if lib.is_file():
            return lib
        print(f"building {what} (once, about a minute) ...", file=sys.stderr, flush=True)
        tmp = out / f"{source.stem}.{os.getpid()}.so"
        cmd = [compiler, "-O3", "-DNDEBUG", "-std=c++17", "-shared", "-fPIC", *(f"-D{d}" for d in DEFINES),
               f"-I{prefix / 'include'}", f"-I{eigen}", str(source), "-o", str(tmp), f"-L{prefix / 'lib'}",
               "-lpinocchio_default", "-lboost_serialization", f"-Wl,-rpath,{prefix / 'lib'}"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            tail = " | ".join(proc.stderr.strip().splitlines()[-3:])
            raise BuildFailed(f"building {source.name} failed: {tail}")
        tmp.rename(lib)
    return lib
