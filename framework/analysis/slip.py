"""Stance slip: how far the tips that carry the robot slide over the ground.

A walking reference is meant to keep the stance foot still (section 7's gait: the feet do not
slide). ``stance_slip`` sums, over the tips, the horizontal travel of each tip between two
samples in which it carries load: its normal force is more than LOAD_SHARE of the total
normal force on all tips (a share, so the figure does not depend on the robot's weight, and
a swing tip brushing the floor does not count as stance).
"""

from __future__ import annotations

import numpy as np

LOAD_SHARE = 0.05


def stance_slip(tip_positions: np.ndarray, tip_forces: np.ndarray) -> float:
    """``tip_positions`` (N, k, 3) world positions of the tips, ``tip_forces`` (N, k, 3)
    their contact forces (z up): the loaded tips' horizontal travel in m."""
    fz = np.clip(tip_forces[:, :, 2], 0.0, None)
    total = fz.sum(axis=1, keepdims=True)
    loaded = (total > 0.0) & (fz > LOAD_SHARE * total)
    held = loaded[1:] & loaded[:-1]
    travel = np.linalg.norm(np.diff(tip_positions[:, :, :2], axis=0), axis=2)
    return float(np.sum(travel[held]))
