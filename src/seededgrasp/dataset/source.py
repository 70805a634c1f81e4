"""What a dataset split provides to its readers: the grasp source interface and its types.

A *grasp source* (the dataset reader :class:`seededgrasp.dataset.reader.SplitReader`, or
:mod:`seededgrasp.train.synthetic`) is indexed gripper -> scene -> object and returns, for
one (gripper, scene, object), a :class:`SceneGrasps`: the scene cloud with normals and
curvature and every ground-truth grasp of that gripper on that object, each with its 8
ground-truth seed indices (the target-object cloud points nearest the palm).

Grasp convention (the whole project's): palm position in the world (the palm point),
hand rotation (3, 3) world-from-hand, joints in the gripper's canonical order.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from seededgrasp.errors import SeededGraspError

NUM_SEEDS = 8  # ground-truth seed points per grasp


@dataclass
class GraspSample:
    """One training example: a scene, one grasp and the seed chosen for it."""

    gripper: str
    scene_points: np.ndarray  # (N, 3) world (table) frame, metres
    scene_normals: np.ndarray  # (N, 3) unit PCA normals
    scene_curvature: np.ndarray  # (N,) surface variation in [0, 1/3]
    seed_indices: np.ndarray  # (8,) the ground-truth seeds of this grasp
    seed_index: int  # the one used (one of seed_indices)
    palm_position: np.ndarray  # (3,)
    hand_rotation: np.ndarray  # (3, 3)
    joints: np.ndarray  # (J,)


@dataclass
class SceneGrasps:
    """All ground-truth grasps of one gripper on one object of one scene (M grasps)."""

    gripper: str
    scene_points: np.ndarray  # (N, 3)
    scene_normals: np.ndarray  # (N, 3)
    scene_curvature: np.ndarray  # (N,)
    palm_positions: np.ndarray  # (M, 3)
    hand_rotations: np.ndarray  # (M, 3, 3)
    joints: np.ndarray  # (M, J)
    seed_indices: np.ndarray  # (M, 8) int indices into the scene cloud

    def __post_init__(self) -> None:
        n, m = len(self.scene_points), len(self.palm_positions)
        shapes = {
            "scene_points": (self.scene_points.shape, (n, 3)),
            "scene_normals": (self.scene_normals.shape, (n, 3)),
            "scene_curvature": (self.scene_curvature.shape, (n,)),
            "palm_positions": (self.palm_positions.shape, (m, 3)),
            "hand_rotations": (self.hand_rotations.shape, (m, 3, 3)),
            "seed_indices": (self.seed_indices.shape, (m, NUM_SEEDS)),
        }
        for name, (got, want) in shapes.items():
            if tuple(got) != want:
                raise SeededGraspError(
                    f"SceneGrasps.{name} has shape {tuple(got)}, expected {want}"
                )
        if self.joints.ndim != 2 or len(self.joints) != m:
            raise SeededGraspError(
                f"SceneGrasps.joints must be (M={m}, J), got {self.joints.shape}"
            )
        if m == 0:
            raise SeededGraspError(
                f"an object with no {self.gripper} grasps was listed by the source"
            )
        if self.seed_indices.min() < 0 or self.seed_indices.max() >= n:
            raise SeededGraspError("SceneGrasps.seed_indices point outside the scene cloud")

    def __len__(self) -> int:
        return len(self.palm_positions)

    def sample(self, i: int, seed_choice: int) -> GraspSample:
        """Grasp ``i`` with its seed number ``seed_choice`` (0..7)."""
        return GraspSample(
            self.gripper,
            self.scene_points,
            self.scene_normals,
            self.scene_curvature,
            self.seed_indices[i],
            int(self.seed_indices[i, seed_choice]),
            self.palm_positions[i],
            self.hand_rotations[i],
            self.joints[i],
        )


@runtime_checkable
class GraspSource(Protocol):
    """What a dataset reader provides for one split (``train`` or ``eval``)."""

    def grippers(self) -> list[str]:
        """Grippers with at least one grasp in this split."""
        ...

    def scenes(self, gripper: str) -> list[str]:
        """Scene ids with at least one grasp of ``gripper``."""
        ...

    def objects(self, gripper: str, scene: str) -> list[str]:
        """Object ids in ``scene`` with at least one grasp of ``gripper``."""
        ...

    def grasps(self, gripper: str, scene: str, obj: str) -> SceneGrasps:
        """The scene cloud and every grasp of ``gripper`` on ``obj`` in ``scene``."""
        ...
