"""A grasp as a hand pose in the world, and the gripper's surface mesh placed at it.

Accepts the grasps the project produces: predict's JSON dicts (``position`` = palm point,
``quaternion`` w x y z, ``joints`` by name), evaluation :class:`~seededgrasp.grasps.world.Grasp`
objects (``palm_pos``, ``quat``, ``joints`` array) and :class:`GraspPose`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import trimesh

from seededgrasp.errors import SeededGraspError
from seededgrasp.geometry import quat_to_matrix


@dataclass(frozen=True)
class GraspPose:
    """Palm point (3,) and hand rotation (3, 3) in the world (world from hand), joints (J,)."""

    palm: np.ndarray
    rotation: np.ndarray
    joints: np.ndarray

    def hand_to_world(self, gripper) -> np.ndarray:
        """4x4 transform of the hand frame: origin = palm - R @ palm_point."""
        T = np.eye(4)
        T[:3, :3] = self.rotation
        T[:3, 3] = self.palm - self.rotation @ np.asarray(gripper.palm_point, np.float64)
        return T


def _joints(joints, gripper) -> np.ndarray:
    if isinstance(joints, dict):
        missing = [n for n in gripper.joint_names if n not in joints]
        if missing:
            raise SeededGraspError(f"grasp joints lack {', '.join(missing)} of {gripper.name}")
        return np.array([float(joints[n]) for n in gripper.joint_names])
    j = np.asarray(joints, np.float64).reshape(-1)
    if len(j) != gripper.num_joints:
        raise SeededGraspError(
            f"a {gripper.name} grasp needs {gripper.num_joints} joint values, got {len(j)}"
        )
    return j


def as_pose(grasp, gripper) -> GraspPose:
    """A :class:`GraspPose` from a predict JSON dict, an evaluation ``Grasp`` or a GraspPose."""
    if isinstance(grasp, GraspPose):
        return grasp
    if isinstance(grasp, dict):
        palm, quat, joints = grasp["position"], grasp["quaternion"], grasp["joints"]
    elif all(hasattr(grasp, a) for a in ("palm_pos", "quat", "joints")):
        palm, quat, joints = grasp.palm_pos, grasp.quat, grasp.joints
    else:
        raise SeededGraspError(
            f"cannot read a grasp from {type(grasp).__name__}: give predict's "
            "JSON dict, an evaluation Grasp or a GraspPose"
        )
    q = np.asarray(quat, np.float64)
    q = q / np.linalg.norm(q)
    return GraspPose(
        np.asarray(palm, np.float64).reshape(3), quat_to_matrix(q), _joints(joints, gripper)
    )


@lru_cache(maxsize=16)
def _body_meshes(gripper, max_faces: int | None) -> dict[str, trimesh.Trimesh]:
    """Collision mesh of each hand body in its body frame, decimated to ~``max_faces`` total."""
    from seededgrasp.grippers.surface import body_meshes

    ids = {gripper.model.body(n).id: n for n in gripper.body_names}
    meshes = {ids[b]: m for b, m in body_meshes(gripper.model, list(ids)).items()}
    total = sum(len(m.faces) for m in meshes.values())
    if max_faces is None or total <= max_faces:
        return meshes
    out = {}
    for name, m in meshes.items():
        want = max(12, int(len(m.faces) * max_faces / total))
        out[name] = decimate(m, want)
    return out


def decimate(mesh: trimesh.Trimesh, faces: int) -> trimesh.Trimesh:
    """``mesh`` reduced to about ``faces`` triangles (quadric decimation), or as is if smaller."""
    if len(mesh.faces) <= faces:
        return mesh
    small = mesh.simplify_quadric_decimation(face_count=int(faces))
    return small if len(small.faces) else mesh


def gripper_mesh(gripper, grasp, max_faces: int | None = 3000) -> trimesh.Trimesh:
    """The gripper's collision surface at the grasp's joints, moved to its pose (world frame)."""
    pose = as_pose(grasp, gripper)
    poses = gripper.fk(pose.joints)
    T_world = pose.hand_to_world(gripper)
    parts = []
    for name, mesh in _body_meshes(gripper, max_faces).items():
        m = mesh.copy()  # the cached body meshes stay in their body frames
        m.apply_transform(T_world @ poses[name])
        parts.append(m)
    return trimesh.util.concatenate(parts)
