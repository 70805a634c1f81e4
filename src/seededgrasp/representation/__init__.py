"""Grasp representation: pose <-> 22-d vector, normalisation, the canonical start grasp."""

from seededgrasp.representation.spec import GRIPPER_NAMES, MAX_JOINTS, GripperSpec, gripper_spec
from seededgrasp.representation.vector import (
    EULER_SEQ,
    GRASP_DIM,
    JOINTS,
    ROT,
    TRANS,
    GraspNormalizer,
    align_rotation,
    canonical_grasp,
    flow_target,
    pad_joints,
    pose_to_vector,
    vector_to_pose,
    wrap_angle,
)

__all__ = [
    "EULER_SEQ",
    "GRASP_DIM",
    "GRIPPER_NAMES",
    "JOINTS",
    "MAX_JOINTS",
    "ROT",
    "TRANS",
    "GraspNormalizer",
    "GripperSpec",
    "align_rotation",
    "canonical_grasp",
    "flow_target",
    "gripper_spec",
    "pad_joints",
    "pose_to_vector",
    "vector_to_pose",
    "wrap_angle",
]
