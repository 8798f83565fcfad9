"""Potentiometer calibration: ADC counts -> joint radians, q = sign * (adc - offset) * scale
(docs/protocol.md), one table per joint in a TOML file."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from biped_adrc.api import ConfigError
from biped_adrc.core import toml  # beyond the API: the file is read as scenarios are

ADC_MAX = 1023
DEFAULT_FILE = Path(__file__).with_name("brat_calibration.toml")


@dataclass(frozen=True)
class Calibration:
    joints: tuple[str, ...]
    offset: np.ndarray
    scale: np.ndarray
    sign: np.ndarray

    def to_radians(self, counts: np.ndarray) -> np.ndarray:
        # sign is +-1: (c - offset) (sign scale) is sign (c - offset) scale to the last bit
        return (np.asarray(counts, dtype=float) - self.offset) * (self.sign * self.scale)

    def to_counts(self, q: np.ndarray) -> np.ndarray:
        """What an ideal 10-bit converter reads at angles q (rounded, clipped to 0..1023)."""
        return np.clip(np.rint(q / (self.sign * self.scale) + self.offset), 0, ADC_MAX).astype(int)

    @classmethod
    def load(cls, path: str | Path | None, joints: tuple[str, ...]) -> "Calibration":
        path = Path(path) if path else DEFAULT_FILE
        where = str(path)
        table = toml.read(path, "calibration file")
        missing = [j for j in joints if j not in table]
        if missing:
            raise ConfigError(f"no table for joint '{missing[0]}'; needs one per joint: {', '.join(joints)}", where)
        extra = sorted(set(table) - set(joints))
        if extra:
            raise ConfigError(f"unknown joint '{extra[0]}'; the robot's joints are {', '.join(joints)}", where)
        rows = []
        for j in joints:
            t = table[j]
            bad = sorted(set(t) - {"offset", "scale", "sign"})
            if bad:
                raise ConfigError(f"[{j}] unknown key '{bad[0]}'; allowed: offset, scale, sign", where)
            try:
                off, sc, sg = float(t.get("offset", 512.0)), float(t["scale"]), float(t.get("sign", 1))
            except (KeyError, TypeError, ValueError):
                raise ConfigError(f"[{j}] needs numbers offset, scale (and sign = 1 or -1)", where) from None
            if not (math.isfinite(off) and math.isfinite(sc) and sc > 0 and sg in (1.0, -1.0)):
                raise ConfigError(f"[{j}] offset finite, scale > 0, sign 1 or -1; got {off}, {sc}, {sg}", where)
            rows.append((off, sc, sg))
        off, sc, sg = (np.array(c) for c in zip(*rows))
        return cls(tuple(joints), off, sc, sg)
