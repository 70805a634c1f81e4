"""Mid-air grasps into a cluttered scene: transform, the method's three checks, seeds.

For each scene object, its passing mid-air grasps (hand pose in the object frame, closed
joints) are moved into the world (scene pose of the object @ grasp pose) and kept only if
(a) the approach points down into the table at least ``approach_min_angle`` below
horizontal, (b) every gripper surface point is at least ``table_clearance`` above the
table, (c) no gripper surface point is deeper than ``max_penetration`` inside any scene
object (convex pieces, :mod:`seededgrasp.grasps.convex`) and, in the scene's MuJoCo world,
no hand contact is deeper than ``max_penetration`` (this catches a neighbour's edge inside
the hand between the sampled points: the lift test's own penetration check). The checks
run batched, cheapest first. Ground-truth seeds: the ``seeds_per_grasp`` cloud points on
the target object nearest the palm centre.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from seededgrasp.errors import check
from seededgrasp.geometry import matrix_to_quat, pose_to_matrix, quat_to_matrix
from seededgrasp.grasps.arrays import INSCENE_FIELDS, Field
from seededgrasp.grasps.config import TransferConfig
from seededgrasp.grasps.convex import convex_set, hull_planes

CHECK_POINTS = 1024
"""Gripper surface points per grasp for the table and penetration checks."""
POINT_SEED = 0
"""Seed of those points (fixed, so a re-check uses the same points)."""
FIELDS: dict[str, Field] = {**INSCENE_FIELDS, "midair_index": Field("int32", ())}
"""The in-scene arrays and one extra: each grasp's row in its mid-air shard."""


def approach_angles(
    R_world: np.ndarray, approach_axis: np.ndarray, table_normal: np.ndarray
) -> np.ndarray:
    """Angle (rad) of each hand's approach below the table plane (> 0: pointing down)."""
    a = R_world @ approach_axis  # (B, 3)
    down = -(a @ table_normal)
    level = np.linalg.norm(a + down[..., None] * table_normal, axis=-1)
    return np.arctan2(down, level)


class SceneGeometry:
    """Scene objects as convex sets with their world poses, and the table plane."""

    def __init__(self, specs, poses: np.ndarray, table_plane=(0.0, 0.0, 1.0, 0.0)) -> None:
        self.convex = [convex_set(s) for s in specs]
        self.poses = np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)
        check(len(self.convex) == len(self.poses), "one pose per scene object is needed")
        plane = np.asarray(table_plane, dtype=np.float64)
        norm = np.linalg.norm(plane[:3])
        self.normal, self.offset = plane[:3] / norm, plane[3] / norm

    def heights(self, pts: np.ndarray) -> np.ndarray:
        return pts @ self.normal + self.offset

    def penetration(self, pts: np.ndarray) -> np.ndarray:
        """Deepest penetration into any object of world points (B, n, 3) -> (B,)."""
        B, n, _ = pts.shape
        flat = pts.reshape(-1, 3)
        out = np.zeros(len(flat))
        for cs, T in zip(self.convex, self.poses, strict=True):
            local = (flat - T[:3, 3]) @ T[:3, :3]
            out = np.maximum(out, cs.depth(local))
        return out.reshape(B, n).max(axis=1)


def transfer_grasps(
    gripper,
    geometry: SceneGeometry,
    points: np.ndarray,
    labels: np.ndarray,
    midair_by_index: dict[int, dict[str, np.ndarray]],
    cfg: TransferConfig | None = None,
    n_points: int = CHECK_POINTS,
    point_seed: int = POINT_SEED,
) -> dict[str, np.ndarray]:
    """The in-scene arrays from plain inputs: ``midair_by_index[k]`` are the mid-air arrays
    of scene object ``k`` (only rows with ``passed`` are used)."""
    cfg = cfg or TransferConfig()
    g = gripper
    S = cfg.seeds_per_grasp
    out: dict[str, list[np.ndarray]] = {k: [] for k in FIELDS}
    for k in sorted(midair_by_index):
        arrays = midair_by_index[k]
        on_obj = np.flatnonzero(np.asarray(labels) == k)
        rows = np.flatnonzero(np.asarray(arrays["passed"], bool))
        if len(rows) == 0 or len(on_obj) == 0:
            continue
        T = geometry.poses[k] @ pose_to_matrix(np.asarray(arrays["pose"], np.float64)[rows])
        joints = np.asarray(arrays["joints"], np.float64)[rows]
        R = T[:, :3, :3]
        angle = approach_angles(R, g.approach_axis, geometry.normal)
        keep = angle >= cfg.approach_min_angle
        rows, T, R, joints, angle = rows[keep], T[keep], R[keep], joints[keep], angle[keep]
        if len(rows) == 0:
            continue
        local = g.surface_points(joints, n_points, point_seed)  # (B, n, 3)
        pts = np.einsum("bij,bnj->bni", R, local) + T[:, None, :3, 3]
        height = geometry.heights(pts).min(axis=1)
        keep = height >= cfg.table_clearance
        rows, T, R, joints, angle, height, pts = (
            a[keep] for a in (rows, T, R, joints, angle, height, pts)
        )
        if len(rows) == 0:
            continue
        pen = geometry.penetration(pts)
        keep = pen <= cfg.max_penetration
        rows, T, R, joints, angle, height, pen = (
            a[keep] for a in (rows, T, R, joints, angle, height, pen)
        )
        if len(rows) == 0:
            continue
        palm = np.einsum("bij,j->bi", R, g.palm_point) + T[:, :3, 3]
        obj_pts = np.asarray(points, np.float64)[on_obj]
        d2 = ((palm[:, None, :] - obj_pts[None]) ** 2).sum(-1)  # (B, M)
        order = np.argsort(d2, axis=1, kind="stable")[:, :S]
        if order.shape[1] < S:  # fewer object points than seeds: repeat the nearest ones
            order = order[:, np.arange(S) % order.shape[1]]
        out["object_index"].append(np.full(len(rows), k, np.int16))
        out["palm_pos"].append(palm)
        out["quat"].append(np.stack([matrix_to_quat(r) for r in R]))
        out["joints"].append(joints)
        out["approach_angle"].append(angle.astype(np.float32))
        out["min_link_height"].append(height.astype(np.float32))
        out["max_penetration"].append(pen.astype(np.float32))
        out["seeds"].append(on_obj[order].astype(np.int32))
        out["midair_index"].append(rows.astype(np.int32))
    dims = {"J": g.num_joints, "S": S}
    return {
        k: (
            np.concatenate(v) if v else np.zeros((0, *(dims.get(d, d) for d in FIELDS[k].tail)))
        ).astype(FIELDS[k].dtype)
        for k, v in out.items()
    }


def contact_depths(world, palm_pos: np.ndarray, quat: np.ndarray, joints: np.ndarray) -> np.ndarray:
    """Deepest MuJoCo contact (m, >= 0) of the hand placed at each grasp in ``world`` (a
    :class:`~seededgrasp.grasps.world.HandWorld`), exactly as the lift test places it."""
    from seededgrasp.grasps.world import Grasp

    out = np.zeros(len(palm_pos))
    for i, (p, q, j) in enumerate(zip(palm_pos, quat, joints, strict=True)):
        world.place(
            Grasp(np.asarray(p, np.float64), np.asarray(q, np.float64), np.asarray(j, np.float64)),
            j,
        )
        out[i] = world.penetration()[0]
    return out


def transfer_scene(
    scene,
    gripper_name: str,
    midair_by_object: dict[str, dict[str, np.ndarray]],
    cfg: TransferConfig | None = None,
    objects=None,
    n_points: int = CHECK_POINTS,
) -> dict[str, np.ndarray]:
    """In-scene grasps of one scene (``seededgrasp.scenes.Scene``) and gripper.

    ``midair_by_object`` maps object ids to their mid-air arrays; objects without an entry
    get no grasps. ``objects`` is the scene's object set (default: the one it records).
    Grasps that pass the point checks are placed in the scene's MuJoCo world; ones with a
    contact deeper than ``max_penetration`` are dropped (``max_penetration`` stores the
    larger of the two depths).
    """
    from seededgrasp.grasps.world import HandWorld
    from seededgrasp.grippers import load

    cfg = cfg or TransferConfig()
    g = load(gripper_name)
    objects = objects if objects is not None else scene.object_set()
    specs = [objects.get(o.id) for o in scene.objects]
    geom = SceneGeometry(specs, np.stack([o.pose for o in scene.objects]), scene.table_plane)
    by_index = {o.label: midair_by_object[o.id] for o in scene.objects if o.id in midair_by_object}
    out = transfer_grasps(g, geom, scene.points, scene.labels, by_index, cfg, n_points)
    if len(out["object_index"]) == 0:
        return out
    depth = contact_depths(
        HandWorld(scene, g, objects), out["palm_pos"], out["quat"], out["joints"]
    )
    keep = depth <= cfg.max_penetration
    out["max_penetration"] = np.maximum(out["max_penetration"], depth).astype(np.float32)
    return {k: v[keep] for k, v in out.items()}


@dataclass(frozen=True)
class GraspCheck:
    """The three values of one in-scene grasp and whether each passes."""

    approach_angle: float
    min_link_height: float
    max_penetration: float
    cfg: TransferConfig
    contact_depth: float = 0.0
    """Deepest MuJoCo hand contact in the scene world (0 when no scene was given)."""

    @property
    def approach_ok(self) -> bool:
        return self.approach_angle >= self.cfg.approach_min_angle

    @property
    def clearance_ok(self) -> bool:
        return self.min_link_height >= self.cfg.table_clearance

    @property
    def penetration_ok(self) -> bool:
        return max(self.max_penetration, self.contact_depth) <= self.cfg.max_penetration

    @property
    def ok(self) -> bool:
        return self.approach_ok and self.clearance_ok and self.penetration_ok


def check_grasp(
    gripper,
    palm_pos,
    quat,
    joints,
    specs,
    poses,
    table_plane=(0.0, 0.0, 1.0, 0.0),
    cfg: TransferConfig | None = None,
    n_points: int = CHECK_POINTS,
    point_seed: int = POINT_SEED,
    scene=None,
    objects=None,
) -> GraspCheck:
    """Re-check one stored in-scene grasp from scratch (no shared fast path).

    The hand frame is rebuilt from the palm position and quaternion; penetration is tested
    point by point against every plane of every collision piece's hull (curved primitives
    by their tessellation, which lies inside the true surface), without pruning. With a
    ``scene``, the contact depth is measured in a freshly compiled scene world too.
    """
    from seededgrasp.grippers import load

    cfg = cfg or TransferConfig()
    g = load(gripper) if isinstance(gripper, str) else gripper
    R = quat_to_matrix(np.asarray(quat, np.float64))
    origin = np.asarray(palm_pos, np.float64) - R @ g.palm_point
    pts = g.surface_points(np.asarray(joints, np.float64), n_points, point_seed) @ R.T + origin
    plane = np.asarray(table_plane, np.float64)
    n, d = plane[:3] / np.linalg.norm(plane[:3]), plane[3] / np.linalg.norm(plane[:3])
    approach = R @ g.approach_axis
    down = -float(approach @ n)
    angle = float(np.arctan2(down, np.linalg.norm(approach + down * n)))
    height = float((pts @ n + d).min())
    deepest = 0.0
    for spec, T in zip(specs, np.asarray(poses, np.float64).reshape(-1, 4, 4), strict=True):
        local = (pts - T[:3, 3]) @ T[:3, :3]
        for part in spec.collision:
            planes = hull_planes(part.to_trimesh().vertices)
            signed = local @ planes[:, :3].T + planes[:, 3]  # (n, P), <= 0 inside
            deepest = max(deepest, float((-signed.max(axis=1)).max()))
    contact = 0.0
    if scene is not None:
        from seededgrasp.grasps.world import HandWorld

        contact = float(
            contact_depths(HandWorld(scene, g, objects), [palm_pos], [quat], [joints])[0]
        )
    return GraspCheck(angle, height, max(deepest, 0.0), cfg, contact)
