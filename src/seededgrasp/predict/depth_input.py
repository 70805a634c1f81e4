"""``predict --depth``: a camera's depth image (+ intrinsics, optional extrinsics, colour
image and target mask) as the scene.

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
from seededgrasp.perception.cameras import Camera
from seededgrasp.perception.depth import (
    DepthCloud,
    Intrinsics,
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
    """Read the files and build the scene (:func:`depth_scene`)."""
    d = read_depth(depth)
    sel = read_mask(mask, d.shape, mask_id) if mask is not None else None
    return depth_scene(
        d,
        read_intrinsics(intrinsics),
        read_extrinsics(extrinsics) if extrinsics is not None else None,
        read_image(rgb) if rgb is not None else None,
        sel,
        cfg,
        Path(depth),
    )


def depth_scene(
    depth_m: np.ndarray,
    intr: Intrinsics,
    T_base_cam: np.ndarray | None = None,
    rgb: np.ndarray | None = None,
    mask: np.ndarray | None = None,
    cfg: CloudConfig | None = None,
    source: Path | None = None,
    table_source: str | None = None,
) -> DepthScene:
    """The scene from a depth image in metres (H, W), its intrinsics, the camera pose in the
    base frame (None: the RANSAC table frame), a registered colour image (H, W, 3) and a
    boolean target mask (H, W); what ``predict --depth`` and the grasp service share."""
    d = np.asarray(depth_m)
    check(d.ndim == 2, f"a depth image is (H, W), got shape {d.shape}")
    cloud = depth_cloud(d, intr, T_base_cam)
    cfg = dataclasses.replace(cfg or CloudConfig(), units="m")  # depth is read in metres
    if cfg.table_z is None and cloud.table_z is not None:
        cfg = dataclasses.replace(cfg, table_z=cloud.table_z)
        table_source = "ransac"
    cam = None
    if rgb is not None:
        check(
            rgb.shape[:2] == d.shape,
            f"the colour image is {rgb.shape[1]}x{rgb.shape[0]}, the depth {d.shape[1]}x"
            f"{d.shape[0]}: register them (same size and intrinsics)",
        )
        cam = Camera("rgb", d.shape[1], d.shape[0], intr.K, cloud.T_world_cam)
    seed = None
    if mask is not None:
        mask = np.asarray(mask, bool)
        check(
            mask.shape == d.shape,
            f"the mask is {mask.shape[1]}x{mask.shape[0]}, the depth {d.shape[1]}x{d.shape[0]}",
        )
        sel = mask[cloud.pixels[:, 0], cloud.pixels[:, 1]]
        check(sel.any(), "no valid depth reading inside the target mask")
        seg = cloud.points[sel]
        top = seg[:, 2] >= np.percentile(seg[:, 2], 80)  # the segment's upper part
        centre = seg[top].mean(axis=0)
        seed = seg[np.argmin(np.linalg.norm(seg - centre, axis=1))]
    name = f"depth {source.name}" if source is not None else "depth image"
    eye = np.asarray(cloud.T_world_cam, np.float64)[:3, 3]  # normals face the camera
    scene = prepare_cloud(
        cloud.points, cfg, rgb, cam, source, name=name, table_source=table_source, viewpoint=eye
    )
    return DepthScene(scene, cloud, seed)
