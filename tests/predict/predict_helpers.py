"""Hand-made clouds (a box on a table) and a top-down camera for the predict tests
(uniquely named module); the tiny checkpoint is shared_helpers'."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from seededgrasp.perception.cameras import Camera, intrinsics

BOX_HALF = np.array([0.03, 0.04, 0.05])  # a 6 x 8 x 10 cm box standing at the origin


def box_on_table(
    n_table: int = 3000, n_box: int = 3000, seed: int = 0, table_z: float = 0.0
) -> np.ndarray:
    """Points of a 0.4 m table patch at ``table_z`` and the five visible faces of a box."""
    rng = np.random.default_rng(seed)
    table = np.c_[rng.uniform(-0.2, 0.2, (n_table, 2)), np.zeros(n_table)]
    table = table[(np.abs(table[:, 0]) > BOX_HALF[0]) | (np.abs(table[:, 1]) > BOX_HALF[1])]
    faces = []
    per = n_box // 5
    h = BOX_HALF
    for axis, sign in ((2, 1), (0, 1), (0, -1), (1, 1), (1, -1)):
        p = rng.uniform(-1, 1, (per, 3)) * h
        p[:, axis] = sign * h[axis]
        faces.append(p)
    box = np.concatenate(faces) + np.array([0, 0, h[2]])
    return np.concatenate([table, box]) + np.array([0.0, 0.0, table_z])


def bev_camera(width: int = 256, height: int = 256) -> Camera:
    """A camera 1 m above the origin looking straight down (image right = +x, up = +y)."""
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])  # OpenCV axes: x right, y down, z forward (down)
    T[:3, 3] = (0.0, 0.0, 1.0)
    return Camera("bev", width, height, intrinsics(width, height, 45.0), T)


def top_down(gripper, palm: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One grasp (1, 3), (1, 3, 3), (1, J): palm at ``palm``, approach axis straight down."""
    a = np.asarray(gripper.approach_axis, np.float64)
    # rotation taking the hand's approach axis to -z (about an axis perpendicular to both)
    from scipy.spatial.transform import Rotation

    R = Rotation.align_vectors([[0.0, 0.0, -1.0]], [a])[0].as_matrix()
    return np.asarray(palm, np.float64)[None], R[None], np.asarray(gripper.open_joints)[None]


def write_camera_files(scene, d: Path) -> Path:
    """A generated scene's BEV camera as a user's files in ``d``: depth.png (mm),
    camera_info.json, extrinsics.json (T_base_cam), rgb.png, seg.png (object label + 1)."""
    import json

    from PIL import Image

    cam = scene.bev_camera
    mm = np.round(np.nan_to_num(scene.bev_depth, nan=0.0) * 1000).astype(np.uint16)
    Image.fromarray(mm).save(d / "depth.png")
    info = {"width": cam.width, "height": cam.height, "K": cam.K.ravel().tolist()}
    (d / "camera_info.json").write_text(json.dumps(info))
    (d / "extrinsics.json").write_text(json.dumps({"T_base_cam": cam.T_world_cam.tolist()}))
    Image.fromarray(scene.bev_rgb).save(d / "rgb.png")
    Image.fromarray((scene.bev_labels + 1).astype(np.uint8)).save(d / "seg.png")  # 0 = table
    return d
