"""From four RGB-D views to the model's scene cloud: fuse, thin, normals, biased FPS.

1. Fuse: every pixel with depth and a known label (object index or table) of the four side
   cameras is unprojected into the world frame; the camera that saw it is kept.
2. Thin: one point per ``voxel`` cube per label (the first in view order), and table points
   only within ``table_margin`` (in x-y) of some object point: "some table around them".
3. Normals + curvature: PCA over ``normal_k`` neighbours of the same label (so an object's
   normals are not smeared into the table or a touching object), oriented towards the
   camera that saw the point.
4. Sample ``num_points`` by farthest-point sampling with a bias away from the table plane:
   ``table_fraction`` of the points come from the table (FPS over the table band), the rest
   from objects (FPS over object points). See docs/scenes.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from seededgrasp.errors import check
from seededgrasp.geometry import farthest_point_sample, pca_normals_curvature
from seededgrasp.labels import IGNORE, TABLE
from seededgrasp.perception.cameras import Camera
from seededgrasp.perception.render import Frame


@dataclass
class SceneCloudConfig:
    """Scene-cloud settings. ``table_fraction`` is the bias strength: 0 = objects only,
    the method's "most points on objects, a few on the table" is the default 0.15."""

    num_points: int = 2048
    table_fraction: float = 0.15
    table_margin: float = 0.05
    voxel: float = 0.003
    normal_k: int = 16
    below_table: float = 0.002

    def __post_init__(self) -> None:
        check(self.num_points >= 16, f"num_points must be >= 16, got {self.num_points}")
        check(
            0.0 <= self.table_fraction <= 1.0,
            f"table_fraction must be in [0, 1], got {self.table_fraction}",
        )
        check(self.table_margin >= 0, f"table_margin must be >= 0 m, got {self.table_margin}")
        check(0 < self.voxel <= 0.05, f"voxel must be in (0, 0.05] m, got {self.voxel}")
        check(3 <= self.normal_k <= 128, f"normal_k must be in 3..128, got {self.normal_k}")


@dataclass
class SceneCloud:
    """The sampled cloud: points (N, 3), unit normals (N, 3), curvature (N,), labels (N,)
    (object index, or ``TABLE``) and view (N,) (index of the camera that saw the point)."""

    points: np.ndarray
    normals: np.ndarray
    curvature: np.ndarray
    labels: np.ndarray
    view: np.ndarray
    dense_count: int = 0


def label_image(frame: Frame, geom_labels: np.ndarray) -> np.ndarray:
    """Per-pixel label (object index, ``TABLE`` or ``IGNORE``) from a frame's geom ids."""
    lut = np.concatenate([geom_labels.astype(np.int16), np.array([IGNORE], np.int16)])
    return lut[np.where(frame.geom >= 0, frame.geom, len(geom_labels))]


def fuse(
    frames: list[Frame], cameras: list[Camera], geom_labels: np.ndarray, below_table: float = 0.002
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World points (N, 3), labels (N,) and camera index (N,) of every labelled pixel."""
    pts, labs, views = [], [], []
    for v, (frame, cam) in enumerate(zip(frames, cameras, strict=True)):
        labels = label_image(frame, geom_labels)
        ok = (frame.depth > 0) & (labels != IGNORE)
        rows, cols = np.nonzero(ok)
        p = cam.unproject(rows, cols, frame.depth[rows, cols])
        keep = p[:, 2] >= -below_table  # drop the table's side faces
        pts.append(p[keep])
        labs.append(labels[rows, cols][keep])
        views.append(np.full(int(keep.sum()), v, np.int8))
    return np.concatenate(pts), np.concatenate(labs), np.concatenate(views)


def thin(points: np.ndarray, labels: np.ndarray, voxel: float, table_margin: float) -> np.ndarray:
    """Indices kept: the first point per (voxel, label), table points near objects only."""
    cells = np.floor(points / voxel).astype(np.int64)
    cells -= cells.min(axis=0)
    span = cells.max(axis=0) + 1
    key = ((labels.astype(np.int64) + 2) * span[0] + cells[:, 0]) * span[1] + cells[:, 1]
    key = key * span[2] + cells[:, 2]
    _, first = np.unique(key, return_index=True)
    keep = np.sort(first)
    on_table = labels[keep] == TABLE
    obj = keep[~on_table]
    tab = keep[on_table]
    if len(obj) and len(tab):
        dist, _ = cKDTree(points[obj, :2]).query(points[tab, :2], distance_upper_bound=table_margin)
        tab = tab[np.isfinite(dist)]
    return np.sort(np.concatenate([obj, tab]))


def normals_by_label(
    points: np.ndarray, labels: np.ndarray, viewpoints: np.ndarray, k: int
) -> tuple[np.ndarray, np.ndarray]:
    """PCA normals and curvature with neighbourhoods that never cross labels.

    Each label's points are shifted 1000 m apart along x, so one k-d tree serves all and no
    neighbourhood spans two labels; normals face ``viewpoints`` (N, 3).
    """
    shift = np.zeros_like(points)
    shift[:, 0] = (labels.astype(np.float64) + 2.0) * 1000.0
    return pca_normals_curvature(points + shift, k=k, viewpoints=viewpoints + shift)


def biased_sample(
    points: np.ndarray, labels: np.ndarray, n: int, table_fraction: float, seed: int
) -> np.ndarray:
    """``n`` indices: FPS over object points and, for ``table_fraction`` of them, over table
    points (either side tops up when the other has too few points)."""
    obj = np.flatnonzero(labels != TABLE)
    tab = np.flatnonzero(labels == TABLE)
    n = min(n, len(points))
    n_tab = min(len(tab), int(round(table_fraction * n)))
    n_obj = min(len(obj), n - n_tab)
    n_tab = min(len(tab), n - n_obj)
    picked = []
    if n_obj:
        picked.append(obj[farthest_point_sample(points[obj], n_obj, seed=seed)])
    if n_tab:
        picked.append(tab[farthest_point_sample(points[tab], n_tab, seed=seed + 1)])
    return np.concatenate(picked) if picked else np.zeros(0, np.int64)


def scene_cloud(
    frames: list[Frame],
    cameras: list[Camera],
    geom_labels: np.ndarray,
    cfg: SceneCloudConfig,
    seed: int = 0,
) -> SceneCloud:
    """The full pipeline (module docstring) from side-camera frames to the sampled cloud."""
    points, labels, view = fuse(frames, cameras, geom_labels, cfg.below_table)
    check(int((labels != TABLE).sum()) > 0, "no object is visible from the side cameras")
    keep = thin(points, labels, cfg.voxel, cfg.table_margin)
    margin = cfg.table_margin
    while len(keep) < cfg.num_points and margin < 1.0:
        # few or small objects: take table points from a wider ring around them
        margin *= 2.0
        keep = thin(points, labels, cfg.voxel, margin)
    points, labels, view = points[keep], labels[keep], view[keep]
    cam_pos = np.stack([c.position for c in cameras])
    idx = biased_sample(points, labels, cfg.num_points, cfg.table_fraction, seed)
    check(
        len(idx) == cfg.num_points,
        f"only {len(idx)} points seen, {cfg.num_points} needed; raise the camera resolution",
    )
    # Normals need the neighbours in the thinned cloud, not only the sampled points.
    normals, curvature = _normals_at(points, labels, cam_pos[view], idx, cfg.normal_k)
    return SceneCloud(
        points[idx].astype(np.float32),
        normals.astype(np.float32),
        curvature.astype(np.float32),
        labels[idx].astype(np.int16),
        view[idx].astype(np.int8),
        dense_count=len(points),
    )


def _normals_at(
    points: np.ndarray, labels: np.ndarray, viewpoints: np.ndarray, idx: np.ndarray, k: int
) -> tuple[np.ndarray, np.ndarray]:
    """Normals/curvature of ``points[idx]`` from neighbourhoods in the whole thinned cloud.

    Only the points in a sampled point's neighbourhood go into the PCA (their k nearest
    there are the same as in the full cloud), which keeps it cheap. A point seen at a grazing
    angle can get the wrong side from its camera; it is flipped when it disagrees with the
    sum of its neighbours' normals.
    """
    shift = np.zeros_like(points)
    shift[:, 0] = (labels.astype(np.float64) + 2.0) * 1000.0
    _, nbr = cKDTree(points + shift).query(points[idx] + shift[idx], k=min(k, len(points)))
    local = np.unique(nbr.reshape(-1))
    n_loc, c_loc = normals_by_label(points[local], labels[local], viewpoints[local], k)
    where = np.searchsorted(local, idx)
    normals, curvature = n_loc[where], c_loc[where]
    votes = n_loc[np.searchsorted(local, nbr)].sum(axis=1)
    normals[np.einsum("ij,ij->i", normals, votes) < 0] *= -1.0
    return normals, curvature
