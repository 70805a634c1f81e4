"""What the model needs to know about a gripper, read from ``seededgrasp.grippers``.

``GripperSpec`` is a small frozen record (joint limits, open joints, palm point, approach
axis, a 1024-point cloud in the palm frame). :func:`gripper_spec` builds it from
``seededgrasp.grippers.load(name)``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from seededgrasp.errors import SeededGraspError

GRIPPER_NAMES = ("franka_panda", "robotiq_3finger", "allegro")
MAX_JOINTS = 16  # the Allegro's count; every joint vector is padded to this


@dataclass(frozen=True, eq=False)
class GripperSpec:
    """Per-gripper facts used by the grasp representation and the robot encoder."""

    name: str
    joint_limits: np.ndarray  # (J, 2) lower, upper in the gripper's canonical order
    open_joints: np.ndarray  # (J,) clamped to the limits
    palm_point: np.ndarray  # (3,) palm point in the hand frame
    approach_axis: np.ndarray  # (3,) unit approach axis in the hand frame
    cloud: np.ndarray  # (n, 3) surface points in the palm frame

    @property
    def num_joints(self) -> int:
        return int(self.joint_limits.shape[0])

    def __post_init__(self) -> None:
        lim = np.asarray(self.joint_limits, dtype=np.float64)
        if lim.ndim != 2 or lim.shape[1] != 2 or not 1 <= lim.shape[0] <= MAX_JOINTS:
            raise SeededGraspError(f"gripper {self.name}: joint_limits must be (J<=16, 2)")
        if (lim[:, 1] < lim[:, 0]).any():
            raise SeededGraspError(f"gripper {self.name}: a joint has upper < lower limit")
        axis = np.asarray(self.approach_axis, dtype=np.float64)
        axis = axis / np.linalg.norm(axis)
        opened = np.clip(np.asarray(self.open_joints, dtype=np.float64), lim[:, 0], lim[:, 1])
        object.__setattr__(self, "joint_limits", lim)
        object.__setattr__(self, "open_joints", opened)
        object.__setattr__(self, "approach_axis", axis)
        object.__setattr__(self, "palm_point", np.asarray(self.palm_point, dtype=np.float64))
        object.__setattr__(self, "cloud", np.asarray(self.cloud, dtype=np.float64))


@functools.lru_cache(maxsize=16)
def gripper_spec(name: str, n_points: int = 1024) -> GripperSpec:
    """The spec of gripper ``name`` (``seededgrasp.grippers.load(name)``)."""
    from seededgrasp import grippers

    g = grippers.load(name)
    return GripperSpec(
        name=g.name,
        joint_limits=np.asarray(g.joint_limits),
        open_joints=np.asarray(g.open_joints),
        palm_point=np.asarray(g.palm_point),
        approach_axis=np.asarray(g.approach_axis),
        cloud=np.asarray(g.point_cloud(n=n_points, seed=0)),
    )
