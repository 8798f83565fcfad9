"""The shapes a robot is drawn with: the URDF's <visual> elements (boxes, cylinders, meshes),
plus simple geometry where the URDF has none.

A body without a visual gets a rod from its joint to each child joint and tip frame, so a
URDF of bare kinematics (or one whose mesh files are missing) still shows its links. Every
tip frame (contact point, where the force arrows start) gets a small ball.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

ROD_RADIUS = 0.015      # m
TIP_RADIUS = 0.025      # m
MIN_ROD = 1e-3          # m: shorter offsets (the planar base's stacked joints) draw nothing
DEFAULT_RGBA = np.array([0.6, 0.6, 0.65, 1.0])


def visual_geometry(model: pin.Model, urdf: Path, tip_frames: tuple[str, ...] = ()) -> pin.GeometryModel:
    """The visual GeometryModel of ``model`` (built from ``urdf``), completed as above."""
    import coal
    try:
        geom = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.VISUAL,
                                     package_dirs=[str(p) for p in list(Path(urdf).resolve().parents)[:4]])
    except (RuntimeError, ValueError):      # a mesh file that cannot be found or read
        geom = pin.GeometryModel()
    drawn = {g.parentJoint for g in geom.geometryObjects}
    for j in range(1, model.njoints):
        if j in drawn:
            continue
        ends = [model.jointPlacements[c] for c in range(j + 1, model.njoints) if model.parents[c] == j]
        ends += [f.placement for f in model.frames
                 if f.parentJoint == j and f.type in (pin.FrameType.OP_FRAME, pin.FrameType.BODY) and f.name in tip_frames]
        for i, end in enumerate(ends):
            rod = _rod(np.asarray(end.translation))
            if rod is not None:
                placement, length = rod
                geom.addGeometryObject(pin.GeometryObject(
                    f"{model.names[j]}_rod{i}", j, placement, coal.Cylinder(ROD_RADIUS, length),
                    "", np.ones(3), False, DEFAULT_RGBA))
    for name in tip_frames:
        if model.existFrame(name):
            f = model.frames[model.getFrameId(name)]
            geom.addGeometryObject(pin.GeometryObject(
                f"{name}_ball", f.parentJoint, f.placement, coal.Sphere(TIP_RADIUS),
                "", np.ones(3), False, DEFAULT_RGBA))
    return geom


def _rod(end: np.ndarray):
    """Placement (centre, z along the rod) and length of a rod from the joint to ``end``."""
    length = float(np.linalg.norm(end))
    if length < MIN_ROD:
        return None
    rotation = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), end / length).toRotationMatrix()
    return pin.SE3(rotation, end / 2), length
