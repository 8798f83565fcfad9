"""Footprints: a small flat disc on the ground where a tip touched down, in its leg's colour.

A touchdown is the tip's normal force (``tip_forces``' z: the ground is the plane z = h)
rising above ON_SHARE of the run's typical contact force, the median of its positive normal
forces; the tip is lifted again once the force falls below OFF_SHARE of it. The median, not
the largest force, sets the scale: a run's first impact can carry a thousand times the load
of its later steps (on the virtual base the legs carry almost nothing). A tip set down again
within RADIUS of one of its footprints (a stance foot chattering on the ground, a step in
place) leaves no second one.

The footprint sits at the tip's position at that tick (the kinematics of ``q_true``, or of
the measured ``y`` where ``q_true`` is NaN) and shows from the first frame at or after its
touchdown on. Node layout: ``footprints/<run>/<tip>_<i>``, keyed visible in the animation
at the first frame (hidden), at its touchdown and at the last frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import meshcat.geometry as mg
import numpy as np

from ..analysis.touchdowns import touchdowns as touch

ON_SHARE = 0.05         # of the median positive normal force: a touchdown
OFF_SHARE = 0.01        # of it: the tip is lifted again
RADIUS = 0.04           # m
THICKNESS = 0.002       # m: its top sits 1 mm over the ground plane, its bottom on the slab


@dataclass
class Footprint:
    row: int                # the log row of the touchdown
    tip: int                # index into the run's tips
    position: np.ndarray    # world (lane offset included), on the ground plane
    frame: int = 0          # the first animation frame that shows it


def touchdowns(forces: np.ndarray) -> list[tuple[int, int]]:
    """(row, tip) of every touchdown in ``forces`` ((N, k, 3), N), in time order."""
    normal = np.asarray(forces, dtype=float)[..., 2]
    positive = normal[np.isfinite(normal) & (normal > 0)]
    if positive.size == 0:
        return []
    scale = float(np.median(positive))
    return touch(normal, ON_SHARE * scale, OFF_SHARE * scale, standing=False)


def place(found: list[tuple[int, int]], tip_at, ground_height: float) -> list[Footprint]:
    """The footprints of ``found`` (touchdowns), ``tip_at(row)`` giving the tips' world
    positions (k, 3) at a row (None where unknown); a tip set down within RADIUS of one of
    its footprints adds none."""
    prints: list[Footprint] = []
    for row, k in found:
        tips = tip_at(row)
        if tips is None or not np.all(np.isfinite(tips[k])):
            continue
        p = np.array([tips[k][0], tips[k][1], ground_height])
        if any(fp.tip == k and np.linalg.norm((p - fp.position)[:2]) < RADIUS for fp in prints):
            continue
        prints.append(Footprint(row, k, p))
    return prints


class FootprintMarks:
    """The footprints of one run under ``footprints/<name>``, ``colors`` (rgb) per tip."""

    def __init__(self, viewer, name: str, prints: list[Footprint], colors, tip_names, frames: int):
        self.prints = prints
        self.frames = frames
        self.paths = []
        materials = [mg.MeshLambertMaterial(color=_hex(c)) for c in colors]
        for i, fp in enumerate(prints):
            path = f"footprints/{name}/{tip_names[fp.tip]}_{i}"
            viewer[path].set_object(mg.Cylinder(THICKNESS, RADIUS), materials[fp.tip])
            pose = np.array([[1.0, 0.0, 0.0, fp.position[0]],       # the cylinder's axis (y) to world z
                             [0.0, 0.0, -1.0, fp.position[1]],
                             [0.0, 1.0, 0.0, fp.position[2]],
                             [0.0, 0.0, 0.0, 1.0]])
            viewer[path].set_transform(pose)
            self.paths.append(path)

    def show(self, target, frame: int, animated: bool = False) -> None:
        """Each footprint visible from its frame on; an animation is keyed only where that
        changes (and at both ends, so every track spans the whole clip)."""
        for fp, path in zip(self.prints, self.paths):
            visible = frame >= fp.frame
            if not animated:
                target[path].set_property("visible", visible)
            elif frame in (0, fp.frame, self.frames - 1):
                target[path].set_property("visible", "boolean", visible)


def _hex(rgb) -> int:
    r, g, b = (int(round(255 * float(c))) for c in rgb[:3])
    return (r << 16) | (g << 8) | b
