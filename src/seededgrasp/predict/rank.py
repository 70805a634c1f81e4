"""Ranking sampled grasps against the scene CLOUD and the table, and by agreement with the seed.

Works on any cloud with normals (a user's cloud has no meshes). For each grasp the gripper's
collision surface is sampled (``points`` per grasp, fixed seed) at its joints and moved to its
pose; then, per grasp:

- ``penetration`` (m): for each gripper point p, its nearest cloud point q with normal n; p is
  *inside* when it lies behind q along n (depth ``(q - p) . n > 0``) and within
  ``lateral_band`` of q across the normal (so points beside an edge do not count). The grasp's
  penetration is the deepest such depth (0 when none).
- ``table_height`` (m): the lowest gripper point's height above the table plane.
- ``seed_distance`` (m): palm to seed point.
- ``approach_cos``: cosine between the hand's approach axis and the direction palm -> seed
  (1 = heading straight at the seed; 1 when the palm is on the seed).

Score (higher is better, a cost in metre-equivalents)::

    score = -(w_pen * max(0, penetration - pen_tolerance)
              + w_table * max(0, table_clearance - table_height)
              + w_seed * seed_distance
              + w_approach * (1 - approach_cos))

``collision_free`` is ``penetration <= max_penetration and table_height >= table_clearance``
(the dataset's thresholds). The grasps are sorted by score (ties keep the sample order).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from seededgrasp.errors import check
from seededgrasp.geometry import rotate
from seededgrasp.parallel import math_threads
from seededgrasp.predict.view import Poses, SceneView

THREADED_QUERY = 16384
"""Points from which a nearest-point query is split over the process's math threads (the
verifier's posed hand: of 9 x 32 x 128 points, those that move, 9 to 25 thousand): below it,
starting threads costs about what they save (2 threads on 2048 cloud points: 0.8 ms against 0.3 at 256 points, 8 against 9 ms at
8192, 20 against 37 ms at 36864)."""


@dataclass(frozen=True)
class RankConfig:
    """Weights and bands of the ranking score (documented in docs/predict.md)."""

    points: int = 256
    """Gripper surface points per grasp for the collision checks."""
    point_seed: int = 0
    """Seed of those points (fixed: the same grasp always gets the same score)."""
    lateral_band: float = 0.01
    """A gripper point counts as inside only within this distance (m) of its nearest cloud
    point across that point's normal (about the cloud's point spacing)."""
    pen_tolerance: float = 0.002
    """Penetration (m) free of cost: the cloud is noisy at the mm level."""
    max_penetration: float = 0.010
    """``collision_free`` threshold on penetration (m), as the dataset's transfer check."""
    table_clearance: float = 0.005
    """Every gripper point should stay this high (m) above the table (dataset check)."""
    w_pen: float = 20.0
    """Cost per metre of penetration beyond the tolerance (1 cm = 0.2 m of seed distance)."""
    w_table: float = 20.0
    """Cost per metre below the table clearance."""
    w_seed: float = 1.0
    """Cost per metre of palm-to-seed distance."""
    w_approach: float = 0.02
    """Cost of approaching at right angles to the seed direction (1 - cos = 1): 2 cm."""

    def __post_init__(self) -> None:
        check(self.points >= 1, f"rank points must be >= 1, got {self.points}")
        for name in (
            "lateral_band",
            "pen_tolerance",
            "max_penetration",
            "table_clearance",
            "w_pen",
            "w_table",
            "w_seed",
            "w_approach",
        ):
            v = getattr(self, name)
            check(np.isfinite(v) and v >= 0, f"rank {name} must be finite and >= 0, got {v}")


@dataclass
class Ranking:
    """Per-grasp checks (K,) and ``order``: grasp indices best first."""

    score: np.ndarray
    penetration: np.ndarray
    table_height: np.ndarray
    seed_distance: np.ndarray
    approach_cos: np.ndarray
    collision_free: np.ndarray
    order: np.ndarray

    def take(self, order: np.ndarray) -> Ranking:
        """The checks in ``order`` (e.g. best first), ``order`` becoming 0..K-1."""
        return Ranking(
            self.score[order],
            self.penetration[order],
            self.table_height[order],
            self.seed_distance[order],
            self.approach_cos[order],
            self.collision_free[order],
            np.arange(len(order)),
        )

    def checks(self, i: int) -> dict[str, float | bool]:
        """The checks of grasp ``i`` as plain numbers."""
        return {
            "penetration_m": float(self.penetration[i]),
            "table_height_m": float(self.table_height[i]),
            "seed_distance_m": float(self.seed_distance[i]),
            "approach_cos": float(self.approach_cos[i]),
            "collision_free": bool(self.collision_free[i]),
        }


def world_surface(
    gripper, palm: np.ndarray, rot: np.ndarray, joints: np.ndarray, n: int, seed: int
) -> np.ndarray:
    """Gripper surface points (K, n, 3) in the world: palm position (K, 3), world-from-hand
    rotation (K, 3, 3), joints (K, J)."""
    local = gripper.surface_points(np.asarray(joints, np.float64), n, seed)  # (K, n, 3) hand
    origin = palm - rotate(rot, np.asarray(gripper.palm_point, np.float64))  # hand frame origin
    return rotate(rot[:, None], local) + origin[:, None]  # (K, n, 3)


def cloud_penetration(
    pts: np.ndarray,
    cloud: np.ndarray,
    normals: np.ndarray,
    lateral_band: float,
    tree: cKDTree | None = None,
) -> np.ndarray:
    """Deepest penetration (m) of each point set (K, n, 3) behind the cloud surface -> (K,)."""
    K, n, _ = pts.shape
    _, _, depth, lateral = nearest_surface(pts.reshape(-1, 3), cloud, normals, tree)
    inside = (depth > 0) & (lateral <= lateral_band)
    return np.where(inside, depth, 0.0).reshape(K, n).max(axis=1)


def nearest_surface(
    flat: np.ndarray, cloud: np.ndarray, normals: np.ndarray, tree: cKDTree | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """For points (M, 3): the index of the nearest cloud point q (M,), the offset to it
    (M, 3), the depth behind q along its normal (> 0: behind the surface) and the distance
    across it (M,)."""
    tree = tree or cKDTree(cloud)
    workers = math_threads() if len(flat) >= THREADED_QUERY else 1  # same result either way
    _, idx = tree.query(flat, workers=workers)
    off = cloud[idx] - flat  # p -> q
    nq = normals[idx]
    depth = np.einsum("ij,ij->i", off, nq)
    return idx, off, depth, np.linalg.norm(off - depth[:, None] * nq, axis=1)


def signed_depth(depth: np.ndarray, lateral: np.ndarray, band: float) -> np.ndarray:
    """Depth behind the cloud (> 0) where a point lies within ``band`` across its nearest
    cloud point's normal; farther across, only its distance in front (<= 0) counts."""
    return np.where(lateral <= band, depth, np.minimum(depth, 0.0))


def plane_height(pts: np.ndarray, plane: np.ndarray) -> np.ndarray:
    """Signed height (m) of points (..., 3) above the plane [a, b, c, d] (any scale)."""
    plane = np.asarray(plane, np.float64)
    scale = np.linalg.norm(plane[:3])
    return pts @ (plane[:3] / scale) + plane[3] / scale


def rank_grasps(
    gripper,
    poses: Poses,
    view: SceneView,
    seed_point: np.ndarray,
    cfg: RankConfig | None = None,
) -> Ranking:
    """Score K grasps on a scene view (cloud, normals, table plane); see the module
    docstring for the score."""
    cfg = cfg or RankConfig()
    palm, rot = poses.palm, poses.rot
    pts = world_surface(gripper, palm, rot, poses.joints, cfg.points, cfg.point_seed)
    pen = cloud_penetration(pts, view.cloud, view.normals, cfg.lateral_band, view.tree)
    height = plane_height(pts, view.plane).min(axis=1)
    to_seed = np.asarray(seed_point, np.float64) - palm
    dist = np.linalg.norm(to_seed, axis=1)
    approach = rot @ np.asarray(gripper.approach_axis, np.float64)  # (K, 3)
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = np.where(dist > 1e-6, np.einsum("ki,ki->k", approach, to_seed) / dist, 1.0)
    cost = (
        cfg.w_pen * np.maximum(0.0, pen - cfg.pen_tolerance)
        + cfg.w_table * np.maximum(0.0, cfg.table_clearance - height)
        + cfg.w_seed * dist
        + cfg.w_approach * (1.0 - cos)
    )
    score = -cost
    free = (pen <= cfg.max_penetration) & (height >= cfg.table_clearance)
    order = np.argsort(-score, kind="stable")
    return Ranking(score, pen, height, dist, cos, free, order)
