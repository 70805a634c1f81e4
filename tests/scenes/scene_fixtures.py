"""A tiny valid scene file made by hand (16 points, 2 objects, 8x8 images): fast fixtures
for the loader's refusals, no physics or rendering."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np

from seededgrasp.perception.cameras import BEV_NAME, VIEW_NAMES
from seededgrasp.scenes.format import write_scene

N, K, H, W = 16, 2, 8, 8


def tiny_arrays() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(0)
    normals = rng.normal(size=(N, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    poses = np.tile(np.eye(4), (K, 1, 1))
    return {
        "points": rng.uniform(-0.2, 0.2, (N, 3)).astype(np.float32),
        "normals": normals.astype(np.float32),
        "curvature": np.zeros(N, np.float32),
        "labels": (np.arange(N) % (K + 1) - 1).astype(np.int16),
        "point_view": np.zeros(N, np.int8),
        "bev_rgb": np.zeros((H, W, 3), np.uint8),
        "bev_depth": np.ones((H, W), np.float32),
        "bev_labels": np.full((H, W), -1, np.int16),
        "view_rgb": np.zeros((4, 4, 4, 3), np.uint8),
        "cam_K": np.tile(np.eye(3), (5, 1, 1)),
        "cam_T": np.tile(np.eye(4), (5, 1, 1)),
        "object_poses": poses,
    }


def tiny_meta() -> dict:
    obj = {"label": 0, "id": "box_0", "name": "box", "description": "a box", "rgb": [1, 0, 0]}
    objects = [
        {**obj, "pos": [0.0, 0.0, 0.05], "quat": [1.0, 0.0, 0.0, 0.0]},
        {**obj, "label": 1, "id": "box_1", "pos": [0.1, 0.0, 0.05], "quat": [1.0, 0, 0, 0]},
    ]
    cams = [{"name": n, "width": 4, "height": 4} for n in VIEW_NAMES]
    cams.append({"name": BEV_NAME, "width": W, "height": H})
    return {
        "seed": 0,
        "index": 0,
        "object_set": "procedural",
        "objects": objects,
        "table": {"plane": [0.0, 0.0, 1.0, 0.0]},
        "cameras": cams,
        "num_points": N,
    }


def write_tiny(path: Path, arrays: dict | None = None, meta: dict | None = None) -> Path:
    """A valid tiny scene, with ``arrays`` / ``meta`` entries replaced."""
    a = {**tiny_arrays(), **(arrays or {})}
    m = {**copy.deepcopy(tiny_meta()), **(meta or {})}
    write_scene(path, a, m)
    return path
