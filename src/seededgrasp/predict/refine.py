"""Refining sampled grasps against the observed cloud and the table (no learning).

A generated grasp is contact-tight, so millimetres of error put a link inside the object
or the table and the lift test fails before it closes. For each grasp: open the pre-shape
toward the gripper's open joints (all the way by default: closing from open holds more
often than from the sampled joints, docs/predict.md), then move the hand back along its approach
axis, in ``step`` increments up to ``max_backoff``, and keep the *first* offset at which
it is free of the cloud (:func:`~seededgrasp.predict.rank.cloud_penetration`) and clear of
the table plane: the pose closest to the predicted one, that is, the hand moved back in to
just short of its first contact. A grasp that is free nowhere on that line keeps its
original pose and is marked unrefined. Only what a robot has is used: the cloud, its
normals and the table plane.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from seededgrasp.errors import check
from seededgrasp.predict.rank import RankConfig, cloud_penetration, plane_height, world_surface
from seededgrasp.predict.view import Poses, SceneView


@dataclass(frozen=True)
class RefineConfig:
    """Pre-shape and back-off of :func:`refine_grasps` (docs/predict.md)."""

    open_fraction: float = 1.0
    """Joints moved this far from the predicted toward the open joints (0: as predicted;
    1: fully open, measured best for every gripper, docs/predict.md)."""
    step: float = 0.0025
    """Back-off increment along the approach axis (m)."""
    max_backoff: float = 0.04
    """Largest back-off tried (m)."""
    points: int = 128
    """Gripper surface points per pose for the checks."""
    max_penetration: float = 0.004
    """A pose is free when no gripper point lies deeper than this behind the cloud (m)."""
    table_clearance: float = 0.005
    """... and every gripper point is this high above the table (m; the dataset's)."""

    def __post_init__(self) -> None:
        check(
            0.0 <= self.open_fraction <= 1.0,
            f"refinement open_fraction must be in [0, 1], got {self.open_fraction}",
        )
        check(
            self.step > 0 and self.max_backoff >= 0,
            f"refinement step must be > 0 and max_backoff >= 0 (m), got {self.step}, "
            f"{self.max_backoff}",
        )
        check(self.points >= 1, f"refinement points must be >= 1, got {self.points}")
        check(
            self.max_penetration >= 0 and self.table_clearance >= 0,
            f"refinement max_penetration and table_clearance must be >= 0 (m), got "
            f"{self.max_penetration}, {self.table_clearance}",
        )


@dataclass
class Refined:
    """Refined poses (K) and, per grasp, the back-off used (m) and whether one was free."""

    poses: Poses
    backoff: np.ndarray
    refined: np.ndarray


def refine_grasps(
    gripper, poses: Poses, view: SceneView, cfg: RefineConfig | None = None
) -> Refined:
    """Refine K grasps against a scene view (cloud, normals, table plane)."""
    cfg = cfg or RefineConfig()
    palm, rot = poses.palm, poses.rot
    K = len(palm)
    q = poses.joints + cfg.open_fraction * (
        np.asarray(gripper.open_joints, np.float64) - poses.joints
    )
    lo, hi = np.asarray(gripper.joint_limits, np.float64).T
    q = np.clip(q, lo, hi)
    offsets = np.arange(0.0, cfg.max_backoff + 1e-9, cfg.step)  # (D,)
    approach = rot @ np.asarray(gripper.approach_axis, np.float64)  # (K, 3) into the object
    # the hand only slides along its approach: pose its surface once per grasp (K, n, 3)
    # and translate it; its lowest point then rises by offset * (approach . -up)
    base = world_surface(gripper, palm, rot, q, cfg.points, RankConfig().point_seed)
    up = view.plane[:3] / np.linalg.norm(view.plane[:3])
    low = plane_height(base, view.plane).min(axis=1)  # (K,) at offset 0
    height = low[:, None] - offsets[None] * (approach @ up)[:, None]  # (K, D)
    table_ok = height >= cfg.table_clearance  # (K, D)
    band = RankConfig().lateral_band
    # offsets in increasing order; a grasp leaves the search at its first free offset, so
    # the cloud is queried only where an answer is still open (same result as the full grid)
    first = np.full(K, -1)
    pending = np.arange(K)
    for j, d in enumerate(offsets):
        test = pending[table_ok[pending, j]]
        if len(test):
            pts = base[test] - d * approach[test, None]  # (k, n, 3)
            pen = cloud_penetration(pts, view.cloud, view.normals, band, view.tree)
            first[test[pen <= cfg.max_penetration]] = j
            pending = pending[first[pending] < 0]
        if not len(pending):
            break
    ok = first >= 0
    first = np.where(ok, first, 0)  # (K,) smallest free offset
    out_palm = np.where(ok[:, None], palm - offsets[first][:, None] * approach, palm)
    out_q = np.where(ok[:, None], q, poses.joints)
    return Refined(Poses(out_palm, rot.copy(), out_q), np.where(ok, offsets[first], 0.0), ok)
