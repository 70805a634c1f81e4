"""The two things every grasp check reads: K hand poses, and the scene as a robot sees it.

Refinement, ranking, the closing contacts and the verifier all take ``Poses`` (palm,
world-from-hand rotation, joints of K grasps) and a ``SceneView`` (the cloud, its normals,
the table plane and one k-d tree of the cloud, built once and shared by every stage).
Only what a robot has is in a view: no meshes, no simulator state.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from seededgrasp.errors import check

Z_UP_TABLE = (0.0, 0.0, 1.0, 0.0)
"""The table plane [a, b, c, d] (a x + b y + c z + d = 0) of a scene that has none: z = 0."""


def scene_table_plane(scene) -> np.ndarray:
    """The table plane [a, b, c, d] (a x + b y + c z + d = 0) of a scene; z = 0 by default."""
    plane = getattr(scene, "table_plane", None)
    return np.array(Z_UP_TABLE) if plane is None else np.asarray(plane, np.float64)


@dataclass(frozen=True)
class SceneView:
    """A cloud (N, 3) with outward normals (N, 3), the table plane [a, b, c, d] and a k-d
    tree of the cloud (built here when not given)."""

    cloud: np.ndarray
    normals: np.ndarray
    plane: np.ndarray = field(default_factory=lambda: np.array(Z_UP_TABLE))
    tree: cKDTree | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        cloud = np.asarray(self.cloud, np.float64)
        normals = np.asarray(self.normals, np.float64)
        plane = np.asarray(self.plane, np.float64).reshape(-1)
        check(
            cloud.ndim == 2 and cloud.shape[1] == 3 and len(cloud) > 0,
            f"a scene view's cloud must be (N, 3) with N >= 1, got {cloud.shape}",
        )
        check(
            normals.shape == cloud.shape,
            f"the cloud's normals must be {cloud.shape} like the cloud, got {normals.shape}",
        )
        check(
            plane.shape == (4,) and np.linalg.norm(plane[:3]) > 0,
            f"the table plane must be [a, b, c, d] with (a, b, c) != 0, got {plane.tolist()}",
        )
        object.__setattr__(self, "cloud", cloud)
        object.__setattr__(self, "normals", normals)
        object.__setattr__(self, "plane", plane)
        if self.tree is None:
            object.__setattr__(self, "tree", cKDTree(cloud))

    @classmethod
    def of(cls, scene, tree: cKDTree | None = None) -> SceneView:
        """The view of a Scene or CloudScene: its points, normals and table plane."""
        return cls(scene.points, scene.normals, scene_table_plane(scene), tree)


@dataclass(frozen=True)
class Poses:
    """K hand poses: palm positions (K, 3), world-from-hand rotations (K, 3, 3) and joints
    (K, J), as float64 (one pose may be given unbatched)."""

    palm: np.ndarray
    rot: np.ndarray
    joints: np.ndarray

    def __post_init__(self) -> None:
        palm = np.asarray(self.palm, np.float64).reshape(-1, 3)
        K = len(palm)
        rot = np.asarray(self.rot, np.float64)
        joints = np.asarray(self.joints, np.float64)
        check(
            rot.size == 9 * K and joints.size % max(K, 1) == 0,
            f"poses need K rotations (K, 3, 3) and joint vectors (K, J) for K = {K} palms, "
            f"got rotations {rot.shape} and joints {joints.shape}",
        )
        object.__setattr__(self, "palm", palm)
        object.__setattr__(self, "rot", rot.reshape(K, 3, 3))
        J = joints.shape[-1] if K == 0 and joints.ndim else -1  # no poses: keep J
        object.__setattr__(self, "joints", joints.reshape(K, J))

    def __len__(self) -> int:
        return len(self.palm)

    def take(self, idx) -> Poses:
        """The poses at ``idx`` (an index array or a boolean mask), in that order."""
        return Poses(self.palm[idx], self.rot[idx], self.joints[idx])
