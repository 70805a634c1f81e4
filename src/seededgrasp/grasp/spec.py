"""What the model needs to know about a gripper, read from ``seededgrasp.grippers``.

``GripperSpec`` is a small frozen record (joint limits, open joints, palm point, approach
axis, a 1024-point cloud in the palm frame). :func:`gripper_spec` builds it from
``seededgrasp.grippers.load(name)``; while that package is not installed it falls back to
procedural stand-ins with the right joint counts so training and tests still run.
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
    """The spec of gripper ``name``; real assets if ``seededgrasp.grippers`` exists."""
    try:
        from seededgrasp import grippers
    except ModuleNotFoundError as exc:  # only a missing package falls back, not a broken one
        if exc.name not in ("seededgrasp.grippers", "seededgrasp"):
            raise
        return standin_spec(name, n_points)
    g = grippers.load(name)
    return GripperSpec(
        name=g.name,
        joint_limits=np.asarray(g.joint_limits),
        open_joints=np.asarray(g.open_joints),
        palm_point=np.asarray(g.palm_point),
        approach_axis=np.asarray(g.approach_axis),
        cloud=np.asarray(g.point_cloud(n=n_points, seed=0)),
    )


# Stand-ins: joint counts, rough limits, MGG open values, palm points and approach axes
# (MGG EF_axis) of the three grippers; the cloud is a box palm with finger bars.
_STANDIN = {
    "franka_panda": ([[0.0, 0.04]] * 2, [0.04, 0.04], [0.0, 0.0, 0.066], [0.0, 0.0, 1.0], 2),
    "robotiq_3finger": (
        [[-0.19, 0.19]] * 2 + [[-0.09, 1.22]] * 3 + [[0.0, 1.57]] * 3 + [[-0.9, 0.68]] * 3,
        [0, 0, -0.0872665, -0.0872665, -0.0872665, 0, 0, 0, 0, 0, 0],
        [0.0, 0.05, 0.0],
        [0.0, 1.0, 0.0],
        3,
    ),
    "allegro": (
        [
            [-0.47, 0.47],
            [0.263, 1.396],
            [-0.47, 0.47],
            [-0.47, 0.47],
            [-0.196, 1.61],
            [-0.105, 1.163],
            [-0.196, 1.61],
            [-0.196, 1.61],
            [-0.174, 1.709],
            [-0.189, 1.644],
            [-0.174, 1.709],
            [-0.174, 1.709],
            [-0.227, 1.618],
            [-0.162, 1.719],
            [-0.227, 1.618],
            [-0.227, 1.618],
        ],
        [
            0,
            0,
            -0.09,
            -0.174533,
            0,
            1.16937,
            0,
            0,
            -0.174533,
            0,
            -0.15708,
            -0.174533,
            0.174533,
            0.174533,
            0.174533,
            0.174533,
        ],
        [0.0125, 0.0, 0.01],
        [1.0, 0.0, 0.0],
        4,
    ),
}


def standin_spec(name: str, n_points: int = 1024) -> GripperSpec:
    """A procedural stand-in for gripper ``name`` (used until the real assets load)."""
    if name not in _STANDIN:
        raise SeededGraspError(f"unknown gripper {name!r}; valid names: {', '.join(GRIPPER_NAMES)}")
    limits, opened, palm, axis, fingers = _STANDIN[name]
    axis = np.asarray(axis, dtype=np.float64)
    rng = np.random.default_rng(len(name))
    # palm: a flat box across the approach axis; fingers: bars along the approach axis
    side = np.eye(3)[np.argmin(np.abs(axis))]
    side = side - side.dot(axis) * axis
    side /= np.linalg.norm(side)
    third = np.cross(axis, side)
    n_palm = n_points // 2
    u = rng.uniform(-1, 1, size=(n_palm, 3))
    palm_pts = u[:, :1] * 0.05 * side + u[:, 1:2] * 0.04 * third + u[:, 2:] * 0.01 * axis
    finger_pts = []
    n_f = n_points - n_palm
    for i in range(n_f):
        f = i % fingers
        off = (f / max(fingers - 1, 1) - 0.5) * 0.08
        s = rng.uniform(0, 0.08)
        finger_pts.append(off * side + s * axis + rng.normal(0, 0.004, 3))
    cloud = np.concatenate([palm_pts, np.asarray(finger_pts)], axis=0)
    return GripperSpec(name, np.asarray(limits), np.asarray(opened), np.asarray(palm), axis, cloud)
