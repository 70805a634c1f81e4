"""``predict --depth``: a camera's depth image (+ intrinsics, optional extrinsics, colour
image and target mask) as the scene, and grasps expressed back in the camera frame.

The depth becomes a cloud in the output frame (:mod:`seededgrasp.perception.depth`: the
robot base frame with ``--extrinsics``, else the RANSAC table frame), which is prepared as
any user cloud (:func:`~seededgrasp.predict.cloud.prepare_cloud`). A colour image
registered to the depth (same intrinsics) lets pixel and VLM seeders look at it; their
pixels map back through the cloud. A target mask gives the seed: the masked point nearest
the top centre of the segment (``point:`` seeder), as Contact-GraspNet's segment maps do.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from seededgrasp.errors import check
from seededgrasp.geometry import matrix_to_quat, quat_to_matrix
from seededgrasp.perception.cameras import Camera
from seededgrasp.perception.depth import (
    DepthCloud,
    depth_cloud,
    read_depth,
    read_extrinsics,
    read_intrinsics,
    read_mask,
)
from seededgrasp.predict.cloud import CloudConfig, CloudScene, prepare_cloud, read_image


@dataclass
class DepthScene:
    """The prepared scene, the cloud it came from and the mask's seed point (if any)."""

    scene: CloudScene
    cloud: DepthCloud
    mask_seed: np.ndarray | None


def load_depth_scene(
    depth: str | Path,
    intrinsics: str | Path,
    extrinsics: str | Path | None = None,
    rgb: str | Path | None = None,
    mask: str | Path | None = None,
    mask_id: int | None = None,
    cfg: CloudConfig | None = None,
) -> DepthScene:
    """Read the files and build the scene (see the module docstring)."""
    d = read_depth(depth)
    intr = read_intrinsics(intrinsics)
    T = read_extrinsics(extrinsics) if extrinsics is not None else None
    cloud = depth_cloud(d, intr, T)
    cfg = cfg or CloudConfig()
    if cfg.table_z is None and cloud.table_z is not None:
        cfg = dataclasses.replace(cfg, table_z=cloud.table_z)
    img = cam = None
    if rgb is not None:
        img = read_image(rgb)
        check(
            img.shape[:2] == d.shape,
            f"the colour image is {img.shape[1]}x{img.shape[0]}, the depth {d.shape[1]}x"
            f"{d.shape[0]}: register them (same size and intrinsics)",
        )
        cam = Camera("rgb", d.shape[1], d.shape[0], intr.K, cloud.T_world_cam)
    seed = None
    if mask is not None:
        sel = read_mask(mask, d.shape, mask_id)[cloud.pixels[:, 0], cloud.pixels[:, 1]]
        check(sel.any(), f"{mask}: no valid depth reading inside the target mask")
        seg = cloud.points[sel]
        top = seg[:, 2] >= np.percentile(seg[:, 2], 80)  # the segment's upper part
        centre = seg[top].mean(axis=0)
        seed = seg[np.argmin(np.linalg.norm(seg - centre, axis=1))]
    scene = prepare_cloud(
        cloud.points, cfg, img, cam, Path(depth), name=f"depth {Path(depth).name}"
    )
    return DepthScene(scene, cloud, seed)


def to_camera_frame(grasps: list[dict], T_world_cam: np.ndarray) -> list[dict]:
    """The grasps' positions and quaternions (world frame) in the camera frame."""
    T = np.linalg.inv(np.asarray(T_world_cam, np.float64))
    out = []
    for g in grasps:
        R = T[:3, :3] @ quat_to_matrix(np.asarray(g["quaternion"], np.float64))
        p = T[:3, :3] @ np.asarray(g["position"], np.float64) + T[:3, 3]
        out.append({**g, "position": p.tolist(), "quaternion": matrix_to_quat(R).tolist()})
    return out
