"""Optional dependencies: each third-party package beyond the core's (pin, example-robot-data,
numpy, scipy) belongs to an extra of pyproject.toml, and a missing one is a one-line error
that names it: ``an MCAP log needs the 'mcap' package: pip install 'biped-adrc[logs]'``.

A module that uses an optional package imports it at its top, as usual; the code that needs
such a module reaches it through :func:`optional_module` (or :func:`require` for the package
itself), where the missing package becomes that error.
"""

from __future__ import annotations

import importlib

from .errors import UserError

#: Top-level import name -> (the package to install, the extra that brings it).
EXTRAS = {
    "cvxpy": ("cvxpy", "tune"),
    "meshcat": ("meshcat", "view"),
    "matplotlib": ("matplotlib", "view"),
    "can": ("python-can", "can"),
    "serial": ("pyserial", "serial"),
    "mcap": ("mcap", "logs"),
    "pyarrow": ("pyarrow", "sweep"),
    "tqdm": ("tqdm", "sweep"),
    "dask": ("dask[distributed]", "dask"),
    "distributed": ("dask[distributed]", "dask"),
    "ray": ("ray", "ray"),
    "mujoco": ("mujoco", "bench"),
}


class MissingExtra(UserError):
    """An optional package that is not installed; ``extra`` is the one that brings it."""

    def __init__(self, what: str, module: str):
        package, extra = EXTRAS.get(module, (module, "all"))
        super().__init__(f"{what} needs the '{package}' package: pip install 'biped-adrc[{extra}]'")
        self.package, self.extra = package, extra


def missing(exc: ModuleNotFoundError, what: str) -> MissingExtra | None:
    """The MissingExtra an import error means, when what is missing is an optional package."""
    root = (exc.name or "").split(".")[0]
    return MissingExtra(what, root) if root in EXTRAS else None


def optional_module(name: str, what: str):
    """``importlib.import_module(name)`` for a module of biped-adrc that imports an optional
    package; ``what`` (e.g. "an MCAP log") says what needs it in the error."""
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as exc:
        error = missing(exc, what)
        if error is None:
            raise
        raise error from None


def require(package: str, what: str):
    """The optional ``package`` itself (its import name), or a MissingExtra."""
    return optional_module(package, what)
