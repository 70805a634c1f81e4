"""BEV pixel <-> scene point, in the VLM's convention: (y, x) normalised to 0..1000.

``y`` runs down the image rows and ``x`` along the columns; 0 is the top/left edge of the
image and 1000 the bottom/right edge, so the centre of pixel (row, col) of an H x W image is
``((row + 0.5) / H * 1000, (col + 0.5) / W * 1000)``. A pixel is unprojected with the BEV
depth (off the objects and the table, the ray meets the table plane z = 0) and snapped to
the nearest cloud point; preferring points of the label the BEV segmentation shows there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from seededgrasp.errors import SeededGraspError
from seededgrasp.perception.cameras import Camera

NORM = 1000.0


@dataclass(frozen=True)
class SeedPoint:
    """Where a BEV pixel lands: the cloud point ``index``/``point``, its ``label`` (object
    index or -1 for the table), the unprojected surface point and the snap distance (m)."""

    index: int
    point: np.ndarray
    label: int
    surface: np.ndarray
    distance: float


def _check_yx(y: float, x: float) -> None:
    for name, v in (("y", y), ("x", x)):
        if not (np.isfinite(v) and 0.0 <= v <= NORM):
            raise SeededGraspError(
                f"pixel {name} = {v} is outside 0..1000; give (y, x) normalised to 0..1000"
            )


def pixel_index(y: float, x: float, height: int, width: int) -> tuple[int, int]:
    """The (row, col) of the pixel that holds normalised (y, x)."""
    _check_yx(y, x)
    row = min(int(y / NORM * height), height - 1)
    col = min(int(x / NORM * width), width - 1)
    return row, col


def unproject_pixel(y: float, x: float, camera: Camera, depth: np.ndarray) -> np.ndarray:
    """World point under normalised pixel (y, x): the BEV depth there, else the table plane."""
    _check_yx(y, x)
    row_c = y / NORM * camera.height - 0.5  # continuous pixel coordinates (centres at ints)
    col_c = x / NORM * camera.width - 0.5
    row, col = pixel_index(y, x, camera.height, camera.width)
    d = float(depth[row, col])
    if d <= 0:  # background: intersect the ray with the table plane z = 0
        ray = camera.unproject([row_c], [col_c], [1.0])[0] - camera.position
        if ray[2] >= 0:
            raise SeededGraspError(f"pixel ({y}, {x}) looks above the horizon; no table there")
        return camera.position + ray * (-camera.position[2] / ray[2])
    return camera.unproject([row_c], [col_c], [d])[0]


def pixel_to_point(
    y: float,
    x: float,
    camera: Camera,
    depth: np.ndarray,
    pixel_labels: np.ndarray,
    points: np.ndarray,
    labels: np.ndarray,
    tree: cKDTree | None = None,
) -> SeedPoint:
    """Snap normalised BEV pixel (y, x) onto the cloud (see the module docstring)."""
    surface = unproject_pixel(y, x, camera, depth)
    row, col = pixel_index(y, x, camera.height, camera.width)
    seen = int(pixel_labels[row, col])
    same = np.flatnonzero(labels == seen) if seen >= 0 else np.zeros(0, np.int64)
    if len(same):
        d = np.linalg.norm(points[same] - surface, axis=1)
        i = int(same[np.argmin(d)])
    else:
        tree = tree or cKDTree(points)
        i = int(tree.query(surface)[1])
    p = np.asarray(points[i], np.float64)
    return SeedPoint(i, p, int(labels[i]), surface, float(np.linalg.norm(p - surface)))


def point_to_pixel(points: np.ndarray, camera: Camera) -> np.ndarray:
    """World point(s) (3,) or (N, 3) -> normalised BEV (y, x), same leading shape + (2,)."""
    p = np.asarray(points, np.float64)
    single = p.ndim == 1
    rc, z = camera.project(p.reshape(-1, 3))
    if (z <= 0).any():
        raise SeededGraspError("a point behind the BEV camera has no pixel")
    yx = np.stack(
        [(rc[:, 0] + 0.5) / camera.height * NORM, (rc[:, 1] + 0.5) / camera.width * NORM], axis=1
    )
    return yx[0] if single else yx
