"""Small objects, analytic hand poses and a synthetic scene for the grasp tests."""

from __future__ import annotations

import numpy as np

from seededgrasp.geometry import matrix_to_quat
from seededgrasp.grasps.candidates import HandGeometry, approach_rotation
from seededgrasp.objects import ObjectSpec, Part


def obj(oid: str, *parts: Part) -> ObjectSpec:
    return ObjectSpec(oid, oid, oid, (0.5, 0.5, 0.5), "test", tuple(parts))


BOX = obj("box", Part("box", (0.02, 0.03, 0.02)))  # 4 x 6 x 4 cm
BALL = obj("ball", Part("sphere", (0.035,)))
CAN = obj("can", Part("cylinder", (0.033, 0.05)))


def panda_on_box_pose(gripper, inset: float = 0.015) -> tuple[np.ndarray, np.ndarray]:
    """Panda from above (+z, approach -z), fingers along x across the 4 cm of BOX."""
    h = HandGeometry(gripper)
    R = np.column_stack([np.cross([1.0, 0, 0], [0, 0, -1.0]), [1.0, 0, 0], [0, 0, -1.0]])
    pos = -R @ (h.approach * (h.tip - inset))
    return pos, matrix_to_quat(R)


def enclosing_pose(gripper, radius: float, standoff: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Hand frame unrotated, the object centre ``radius + standoff`` in front of the palm."""
    pos = -(gripper.palm_point + gripper.approach_axis * (radius + standoff))
    return pos, np.array([1.0, 0, 0, 0])


def down_rotation(gripper, roll: float = 0.0) -> np.ndarray:
    """A hand rotation whose approach axis points straight down (world -z)."""
    return approach_rotation(gripper.approach_axis, np.array([0, 0, -1.0]), roll)


def surface_cloud(
    specs, poses, n_per_object: int = 300, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """A labelled scene cloud: points on each object's surface (world) plus table points."""
    rng = np.random.default_rng(seed)
    pts, labels = [], []
    for k, (s, T) in enumerate(zip(specs, poses, strict=True)):
        p = s.surface.sample(n_per_object, seed=int(rng.integers(1 << 31)))
        pts.append(p @ T[:3, :3].T + T[:3, 3])
        labels.append(np.full(len(p), k))
    table = np.column_stack([rng.uniform(-0.3, 0.3, (200, 2)), np.zeros(200)])
    pts.append(table)
    labels.append(np.full(200, -1))
    return np.concatenate(pts), np.concatenate(labels).astype(np.int16)
