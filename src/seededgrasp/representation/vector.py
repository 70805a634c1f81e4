"""The grasp vector g = (T, R, theta) the flow model works on, and its normalisation.

Layout (22 numbers): ``[0:3]`` palm position minus the seed point (metres), ``[3:6]`` Euler
angles of the *approach frame* (radians, scipy ``"xyz"`` = extrinsic roll-pitch-yaw, so
``R = Rz(c) @ Ry(b) @ Rx(a)``), ``[6:22]`` joints in the gripper's canonical order padded
with zeros to 16, plus a separate 0/1 mask. The approach frame is the hand frame turned so
its z axis is the gripper's approach axis (``R_frame = R_hand @ align(spec)``): a top-down
grasp then has pitch 0, far from the Euler singularity at pitch = +-pi/2, for every gripper.
Angles are wrapped to (-pi, pi]; see :func:`wrap_angle` and ``docs/model.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from seededgrasp.errors import SeededGraspError
from seededgrasp.representation.spec import MAX_JOINTS, GripperSpec

EULER_SEQ = "xyz"  # extrinsic x, then y, then z (scipy lowercase)
TRANS = slice(0, 3)
ROT = slice(3, 6)
JOINTS = slice(6, 6 + MAX_JOINTS)
GRASP_DIM = 6 + MAX_JOINTS


def wrap_angle(a):
    """Wrap angles to (-pi, pi]; works on numpy arrays and torch tensors alike."""
    two_pi = 2.0 * np.pi
    q = (np.pi - a) / two_pi
    floor = q.floor() if type(q).__module__.startswith("torch") else np.floor(q)
    return a + two_pi * floor


def align_rotation(approach_axis: np.ndarray) -> np.ndarray:
    """Fixed hand->approach-frame rotation: maps e_z onto ``approach_axis`` (shortest arc)."""
    axis = np.asarray(approach_axis, dtype=np.float64)
    axis = axis / np.linalg.norm(axis)
    z = np.array([0.0, 0.0, 1.0])
    cross = np.cross(z, axis)
    s, c = np.linalg.norm(cross), float(z.dot(axis))
    if s < 1e-9:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    return Rotation.from_rotvec(cross / s * np.arctan2(s, c)).as_matrix()


def pad_joints(joints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(..., J) joints -> (..., 16) zero-padded joints and (16,) float mask."""
    joints = np.asarray(joints, dtype=np.float64)
    n = joints.shape[-1]
    if n > MAX_JOINTS:
        raise SeededGraspError(f"a grasp has {n} joints; at most {MAX_JOINTS} are supported")
    padded = np.zeros(joints.shape[:-1] + (MAX_JOINTS,))
    padded[..., :n] = joints
    mask = np.zeros(MAX_JOINTS)
    mask[:n] = 1.0
    return padded, mask


def pose_to_vector(
    palm_position: np.ndarray,
    hand_rotation: np.ndarray,
    joints: np.ndarray,
    seed_point: np.ndarray,
    spec: GripperSpec,
) -> np.ndarray:
    """Raw (unnormalised) grasp vectors (..., 22) from world poses relative to the seed."""
    palm = np.asarray(palm_position, dtype=np.float64)
    rot = np.asarray(hand_rotation, dtype=np.float64)
    joints = np.asarray(joints, dtype=np.float64)
    if joints.shape[-1] != spec.num_joints:
        raise SeededGraspError(
            f"{spec.name} has {spec.num_joints} joints, the grasp gives {joints.shape[-1]}"
        )
    frame = rot @ align_rotation(spec.approach_axis)
    euler = Rotation.from_matrix(frame.reshape(-1, 3, 3)).as_euler(EULER_SEQ)
    euler = wrap_angle(euler.reshape(palm.shape[:-1] + (3,)))
    padded, _ = pad_joints(joints)
    return np.concatenate([palm - np.asarray(seed_point, float), euler, padded], axis=-1)


def vector_to_pose(
    vec: np.ndarray, seed_point: np.ndarray, spec: GripperSpec
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Inverse of :func:`pose_to_vector`: palm (..., 3), hand rotation (..., 3, 3), joints."""
    vec = np.asarray(vec, dtype=np.float64)
    palm = vec[..., TRANS] + np.asarray(seed_point, float)
    frame = Rotation.from_euler(EULER_SEQ, vec[..., ROT].reshape(-1, 3)).as_matrix()
    rot = (frame @ align_rotation(spec.approach_axis).T).reshape(vec.shape[:-1] + (3, 3))
    return palm, rot, vec[..., 6 : 6 + spec.num_joints].copy()


def canonical_grasp(
    seed_point: np.ndarray, seed_normal: np.ndarray, spec: GripperSpec, standoff: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The flow's start: palm on the seed normal at ``standoff``, approach toward the seed.

    The roll about the approach axis is fixed: the approach frame's x axis is world x
    projected off the approach axis (world y when the approach is along x). Joints are
    the gripper's open joints. Returns palm (3,), hand rotation (3, 3), joints (J,).
    """
    p = np.asarray(seed_point, dtype=np.float64)
    n = np.asarray(seed_normal, dtype=np.float64)
    n = n / max(np.linalg.norm(n), 1e-12)
    z = -n
    ref = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = ref - ref.dot(z) * z
    x /= np.linalg.norm(x)
    frame = np.stack([x, np.cross(z, x), z], axis=1)
    rot = frame @ align_rotation(spec.approach_axis).T
    return p + standoff * n, rot, spec.open_joints.copy()


@dataclass
class GraspNormalizer:
    """Min-max normalisation of grasp vectors to [-1, 1], with joint bounds per gripper.

    Translation bounds are +-``trans_bound`` metres per axis for every gripper, angles
    +-pi, joints the gripper's limits; padded joints get (-1, 1) so they stay 0. Values
    outside the bounds are not clipped (the round trip is exact).
    """

    trans_bound: float = 0.15
    lower: dict[str, np.ndarray] = field(default_factory=dict)
    upper: dict[str, np.ndarray] = field(default_factory=dict)
    masks: dict[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.trans_bound > 0:
            raise SeededGraspError(f"trans_bound must be > 0 metres, got {self.trans_bound}")

    @classmethod
    def for_grippers(cls, specs: list[GripperSpec], trans_bound: float = 0.15) -> GraspNormalizer:
        norm = cls(trans_bound=trans_bound)
        for spec in specs:
            norm.add(spec)
        return norm

    def add(self, spec: GripperSpec) -> None:
        lo = np.concatenate([-np.full(3, self.trans_bound), -np.full(3, np.pi), -np.ones(16)])
        hi = -lo.copy()
        j = spec.num_joints
        lim = spec.joint_limits.copy()
        span = lim[:, 1] - lim[:, 0]
        lim[span < 1e-9] += np.array([-1e-3, 1e-3])  # a fixed joint still divides safely
        lo[6 : 6 + j], hi[6 : 6 + j] = lim[:, 0], lim[:, 1]
        self.lower[spec.name], self.upper[spec.name] = lo, hi
        self.masks[spec.name] = pad_joints(np.zeros(j))[1]

    def _bounds(self, gripper: str) -> tuple[np.ndarray, np.ndarray]:
        if gripper not in self.lower:
            raise SeededGraspError(
                f"no normalisation bounds for gripper {gripper!r}; known: {', '.join(self.lower)}"
            )
        return self.lower[gripper], self.upper[gripper]

    def normalize(self, vec: np.ndarray, gripper: str) -> np.ndarray:
        lo, hi = self._bounds(gripper)
        return 2.0 * (np.asarray(vec, float) - lo) / (hi - lo) - 1.0

    def denormalize(self, vec: np.ndarray, gripper: str) -> np.ndarray:
        lo, hi = self._bounds(gripper)
        return (np.asarray(vec, float) + 1.0) * 0.5 * (hi - lo) + lo

    def angle_period(self, gripper: str) -> np.ndarray:
        """(3,) the 2*pi period of the Euler angles expressed in normalised units."""
        lo, hi = self._bounds(gripper)
        return 2.0 * (2.0 * np.pi) / (hi[ROT] - lo[ROT])

    def state_dict(self) -> dict:
        return {
            "trans_bound": self.trans_bound,
            "lower": {k: v.tolist() for k, v in self.lower.items()},
            "upper": {k: v.tolist() for k, v in self.upper.items()},
            "masks": {k: v.tolist() for k, v in self.masks.items()},
        }

    @classmethod
    def from_state_dict(cls, state: dict) -> GraspNormalizer:
        return cls(
            trans_bound=float(state["trans_bound"]),
            lower={k: np.asarray(v) for k, v in state["lower"].items()},
            upper={k: np.asarray(v) for k, v in state["upper"].items()},
            masks={k: np.asarray(v) for k, v in state["masks"].items()},
        )


def flow_target(x0: np.ndarray, x1: np.ndarray, period: np.ndarray) -> np.ndarray:
    """x1 with each Euler angle replaced by its representative nearest to x0.

    In normalised units the angles have period ``period`` (2 for +-pi bounds); the
    difference x1 - x0 of each angle is wrapped to (-period/2, period/2], so the straight
    path x0 -> x1 turns the short way round and still ends on the same rotation.
    """
    x1 = np.array(x1, dtype=np.float64, copy=True)
    d = x1[..., ROT] - x0[..., ROT]
    x1[..., ROT] = x0[..., ROT] + wrap_angle(d * (np.pi * 2 / period)) * (period / (np.pi * 2))
    return x1
