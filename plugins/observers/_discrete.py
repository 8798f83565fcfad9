"""Small pieces shared by the observer plugins: per-coordinate parameters and the exact
Taylor map of an integrator chain."""

from __future__ import annotations

from math import factorial

import numpy as np

from biped_adrc.api import ConfigError


def validated(params):
    """Run the parameters' own checks also when they were built in code, not from TOML."""
    try:
        params.validate()
    except ValueError as exc:
        raise ConfigError(str(exc), "[observer]") from None
    return params


def per_coordinate(value, n: int, key: str, where: str = "[observer]") -> np.ndarray:
    """A float, or a list of n floats (declared order), as an n-vector of positive values."""
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.size == 1:
        arr = np.full(n, arr[0])
    if arr.shape != (n,):
        raise ConfigError(f"key '{key}' needs one value or {n} (one per coordinate), got {arr.size}", where)
    if not np.all(arr > 0):
        raise ConfigError(f"key '{key}' must be positive, got {arr.tolist()}", where)
    return arr


def chain_exponential(order: int, tau: float) -> np.ndarray:
    """exp(tau S) for the (order+1)-state integrator chain S (nilpotent, so the Taylor
    series ends): entry (i, j) = tau^(j-i) / (j-i)! for j >= i. With tau < 0 it is the
    exact inverse, which refers an estimate back in time."""
    P = np.zeros((order + 1, order + 1))
    for i in range(order + 1):
        for j in range(i, order + 1):
            P[i, j] = tau ** (j - i) / factorial(j - i)
    return P
