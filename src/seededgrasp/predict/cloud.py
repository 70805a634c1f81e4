"""A user's own point cloud as a scene: normals, curvature, 2048 points, table, objects, BEV.

``load_cloud`` reads a ``.ply`` / ``.npy`` (N, 3) cloud in a world frame with z up (metres),
checks it, finds the table plane (horizontal, at the densest low height unless ``table_z`` is
given), estimates PCA normals and curvature (oriented toward the camera when one is given,
else upward), samples ``num_points`` by farthest-point sampling (a table share as in
generated scenes) and splits the non-table points into objects (connected components). With a BEV image and its camera the result also maps pixels
to points, so every seeder that only needs ``points``/``labels``/``bev_*`` works on it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Literal

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from seededgrasp.errors import SeededGraspError, check
from seededgrasp.geometry import (
    check_points,
    farthest_point_sample,
    outward_normals_curvature,
    pca_normals_curvature,
)
from seededgrasp.labels import IGNORE, TABLE
from seededgrasp.perception import pixels
from seededgrasp.perception.cameras import Camera
from seededgrasp.scenes.scene import SceneObject

MIN_POINTS = 100
"""A user cloud needs at least this many points (normals use 16 neighbours)."""
CLOUD_SUFFIXES = (".ply", ".pcd", ".npy")
UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001}  # input unit -> metres


@dataclass(frozen=True)
class CloudConfig:
    """How a user cloud is prepared (the model's inputs use the method's numbers)."""

    num_points: int = 2048
    """Points the model sees (the method's scene cloud size); FPS from the user's cloud."""
    dense_points: int = 20000
    """Normals are estimated on the cloud FPS-thinned to at most this many points."""
    table_fraction: float = 0.15
    """Share of the sampled points taken on the table (the bias of generated scenes)."""
    normal_k: int = 16
    """Neighbours for the PCA normals and curvature (as for generated scenes), computed
    separately on the table and the object points so they do not smear into each other."""
    table_z: float | None = None
    """Table height (m, world z); None estimates it: the most populated 2 mm height bin
    among the lower half of the points, or the lowest point if no bin holds 5% of them."""
    table_band: float = 0.005
    """Points at most this far (m) above the table plane are table points."""
    object_radius: float = 0.015
    """Object points closer than this (m) belong to the same object (connected components)."""
    seed: int = 0
    """Start point of the farthest-point sampling."""
    units: Literal["m", "cm", "mm"] = "m"
    """Units of the input coordinates; the cloud is scaled to metres and every output is
    in metres."""
    max_extent: float = 5.0
    """Refuse a cloud wider than this (m, 1st-99th percentile box): a table scene is about
    a metre across, so a wider one is almost surely in other units."""
    min_extent: float = 0.02
    """Refuse a cloud narrower than this (m): too small to hold a graspable object."""
    max_below_share: float = 0.5
    """Refuse a cloud with more than this share of its input points over 3 cm below the
    table (a z axis that is not up, a --table-z too high); fewer are dropped (a floor seen
    past the table's edge)."""
    max_object_height: float = 0.6
    """Refuse a cloud whose 95th-percentile height above the table exceeds this (m): the
    table found is a floor below the real one (or --table-z is too low)."""
    min_object_points: int = 20
    """Refuse a cloud with fewer points than this (of ``num_points``) above the table: no
    object stands on it, or the cloud has no table (a segmented object alone)."""

    def __post_init__(self) -> None:
        check(self.num_points >= MIN_POINTS, f"num_points must be >= {MIN_POINTS}")
        check(3 <= self.normal_k <= self.num_points, "normal_k must be in 3..num_points")
        check(self.dense_points >= self.num_points, "dense_points must be >= num_points")
        check(0.0 <= self.table_fraction <= 1.0, "table_fraction must be in [0, 1]")
        check(self.table_band >= 0, f"table_band must be >= 0 m, got {self.table_band}")
        check(self.object_radius > 0, f"object_radius must be > 0 m, got {self.object_radius}")
        check(self.table_z is None or np.isfinite(self.table_z), "table_z must be finite")
        check(self.units in UNITS, f"units must be one of {', '.join(UNITS)}, got {self.units!r}")
        check(0 < self.min_extent < self.max_extent, "need 0 < min_extent < max_extent (m)")
        check(0 <= self.max_below_share <= 1, "max_below_share must be in [0, 1]")
        check(self.max_object_height > 0, "max_object_height must be > 0 m")
        check(self.min_object_points >= 1, "min_object_points must be >= 1")


def read_points(path: str | Path) -> np.ndarray:
    """The (N, 3) points of a ``.npy`` array, a ``.ply`` file (vertices) or a ``.pcd`` file
    (PCL's format, ascii / binary / binary_compressed, via pypcd4), unchecked."""
    path = Path(path)
    if not path.is_file():
        raise SeededGraspError(f"no cloud file at {path}")
    suffix = path.suffix.lower()
    if suffix == ".npy":
        from seededgrasp.io import read_npy

        return read_npy(path)
    if suffix == ".ply":
        import trimesh

        try:
            geom = trimesh.load(path, force=None)
        except Exception as exc:
            raise SeededGraspError(
                f"{path} is not a readable .ply file ({type(exc).__name__})"
            ) from None
        verts = getattr(geom, "vertices", None)
        if verts is None:
            raise SeededGraspError(f"{path} holds no points (expected a point cloud or mesh)")
        return np.asarray(verts)
    if suffix == ".pcd":
        from pypcd4 import PointCloud

        try:
            pc = PointCloud.from_path(path)
        except Exception as exc:  # noqa: BLE001 - any parse failure of a user file
            raise SeededGraspError(
                f"{path} is not a readable .pcd file ({type(exc).__name__})"
            ) from None
        missing = [f for f in ("x", "y", "z") if f not in pc.fields]
        if missing:
            raise SeededGraspError(
                f"{path} has no {', '.join(missing)} field (fields: {pc.fields})"
            )
        return np.asarray(pc.numpy(("x", "y", "z")), np.float64)
    raise SeededGraspError(f"{path}: a cloud must be {' or '.join(CLOUD_SUFFIXES)}")


def read_camera(path: str | Path, width: int, height: int) -> Camera:
    """A camera JSON: ``K`` (3x3 intrinsics, pixel centres at integers) and ``T_world_cam``
    (4x4 camera-to-world, OpenCV axes: x right, y down, z forward)."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
        K = np.asarray(data["K"], np.float64)
        T = np.asarray(data["T_world_cam"], np.float64)
    except FileNotFoundError:
        raise SeededGraspError(f"no camera file at {path}") from None
    except (ValueError, KeyError, TypeError):
        raise SeededGraspError(
            f"{path} must be JSON with 'K' (3x3) and 'T_world_cam' (4x4, "
            "camera to world, OpenCV axes)"
        ) from None
    check(
        K.shape == (3, 3) and T.shape == (4, 4) and np.isfinite(K).all() and np.isfinite(T).all(),
        f"{path}: 'K' must be 3x3 and 'T_world_cam' 4x4, finite",
    )
    R = T[:3, :3]
    check(
        np.allclose(R @ R.T, np.eye(3), atol=1e-4)
        and np.linalg.det(R) > 0
        and np.allclose(T[3], [0, 0, 0, 1]),
        f"{path}: 'T_world_cam' is not a rigid motion (a rotation, det +1, over the row 0 0 0 1)",
    )
    return Camera("bev", int(width), int(height), K, T)


def read_image(path: str | Path) -> np.ndarray:
    """An RGB image (H, W, 3) uint8 from a PNG/JPEG (or a .npy array)."""
    path = Path(path)
    if not path.is_file():
        raise SeededGraspError(f"no BEV image at {path}")
    if path.suffix.lower() == ".npy":
        img = np.load(path, allow_pickle=False)
    else:
        from PIL import Image

        try:
            with Image.open(path) as im:
                img = np.asarray(im.convert("RGB"))
        except Exception as exc:
            raise SeededGraspError(
                f"{path} is not a readable image ({type(exc).__name__})"
            ) from None
    check(
        img.ndim == 3 and img.shape[2] == 3 and img.dtype == np.uint8,
        f"{path}: the BEV image must be RGB uint8 (H, W, 3), got {img.dtype} {img.shape}",
    )
    return img


def estimate_table_z(points: np.ndarray, max_object_height: float = 0.6) -> float:
    """Height of the horizontal table: the lowest dense 2 mm bin (5 % of the points or more)
    with at most 5 % of the points over ``max_object_height`` above it, at its local peak.

    A floor seen past the table's edge or around it is a dense plane too, but the table and
    its objects stand 0.7 m or more above it; objects' tops are dense planes above the
    table. With no dense bin (no table in view), the lowest point.
    """
    z = points[:, 2]
    bins = np.arange(z.min(), z.max() + 0.004, 0.002)
    if len(bins) < 2:
        return float(z.min())
    counts, edges = np.histogram(z, bins=bins)
    dense = np.flatnonzero(counts >= 0.05 * len(z))
    if not len(dense):
        return float(z.min())
    ordered = np.sort(z)
    for b in dense:
        b += int(np.argmax(counts[b : b + 3]))  # a noisy plane spans a few bins
        in_bin = z[(z >= edges[b]) & (z <= edges[b + 1])]
        height = float(np.median(in_bin))
        over = 1.0 - np.searchsorted(ordered, height + max_object_height, "right") / len(z)
        if over <= 0.05:
            return height
    return height


def object_labels(points: np.ndarray, on_table: np.ndarray, radius: float) -> np.ndarray:
    """Labels (N,): -1 on the table, else object index 0.. by size (connected components)."""
    labels = np.full(len(points), TABLE, np.int64)
    idx = np.flatnonzero(~on_table)
    if not len(idx):
        return labels
    pairs = cKDTree(points[idx]).query_pairs(radius, output_type="ndarray")
    graph = coo_matrix(
        (np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(idx), len(idx))
    )
    _, comp = connected_components(graph, directed=False)
    sizes = np.bincount(comp)
    order = np.argsort(-sizes, kind="stable")  # largest object = label 0
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    labels[idx] = rank[comp]
    return labels


class CloudScene:
    """A user's cloud prepared like a scene: ``points`` (num_points, 3), ``normals``,
    ``curvature``, ``labels`` (-1 table), ``objects``, ``table_plane``; with a BEV image and
    camera also ``bev_rgb``, ``bev_depth``, ``bev_labels``, ``pixel_to_point``."""

    def __init__(
        self,
        points: np.ndarray,
        normals: np.ndarray,
        curvature: np.ndarray,
        labels: np.ndarray,
        table_z: float,
        bev_rgb: np.ndarray | None = None,
        camera: Camera | None = None,
        path: Path | None = None,
    ) -> None:
        self.points, self.normals, self.curvature, self.labels = points, normals, curvature, labels
        self.table_plane = np.array([0.0, 0.0, 1.0, -table_z])
        self.bev_rgb, self.camera, self.path = bev_rgb, camera, path
        self.objects: list[SceneObject] = []
        for k in range(int(labels.max()) + 1 if len(labels) else 0):
            centre = points[labels == k].mean(axis=0)
            pose = np.eye(4)
            pose[:3, 3] = centre
            self.objects.append(
                SceneObject(
                    k,
                    f"cluster{k}",
                    f"object {k}",
                    "",
                    (0.5, 0.5, 0.5),
                    centre,
                    np.array([1.0, 0, 0, 0]),
                    pose,
                )
            )

    def __repr__(self) -> str:
        return f"CloudScene({len(self.points)} points, {len(self.objects)} objects)"

    @property
    def has_bev(self) -> bool:
        return self.bev_rgb is not None and self.camera is not None

    def object_of(self, label: int) -> SceneObject | None:
        return None if label == TABLE else self.objects[label]

    def _need_bev(self) -> None:
        if not self.has_bev:
            raise SeededGraspError(
                "this point cloud has no BEV image: pixel and VLM seeders "
                "need --bev-image and --camera; without them use "
                "--seeder point:X,Y,Z"
            )

    @cached_property
    def _bev_maps(self) -> tuple[np.ndarray, np.ndarray]:
        """(depth, labels) images: the cloud splatted into the BEV camera, nearest point wins."""
        self._need_bev()
        cam = self.camera
        rc, z = cam.project(self.points)
        depth = np.zeros((cam.height, cam.width), np.float32)
        labels = np.full((cam.height, cam.width), IGNORE, np.int16)
        ok = np.flatnonzero(z > 0)
        if not len(ok):
            return depth, labels
        # splat radius: the median pixel spacing of neighbouring projected points
        d, _ = cKDTree(rc[ok]).query(rc[ok], k=min(2, len(ok)))
        r = int(np.clip(np.ceil(np.median(d[:, -1])), 1, 16))
        dy, dx = np.mgrid[-r : r + 1, -r : r + 1]
        disc = dy.ravel() ** 2 + dx.ravel() ** 2 <= r * r
        dy, dx = dy.ravel()[disc], dx.ravel()[disc]
        centre = np.floor(rc[ok] + 0.5).astype(np.int64)  # pixel centres are at integers
        rows = (centre[:, :1] + dy).ravel()
        cols = (centre[:, 1:] + dx).ravel()
        who = np.repeat(ok, len(dy))
        inside = (rows >= 0) & (rows < cam.height) & (cols >= 0) & (cols < cam.width)
        rows, cols, who = rows[inside], cols[inside], who[inside]
        flat = rows * cam.width + cols
        order = np.lexsort((z[who], flat))  # by pixel, then nearest first
        flat, who = flat[order], who[order]
        first = np.r_[True, flat[1:] != flat[:-1]]
        depth.ravel()[flat[first]] = z[who[first]]
        labels.ravel()[flat[first]] = self.labels[who[first]]
        return depth, labels

    @property
    def bev_depth(self) -> np.ndarray:
        return self._bev_maps[0]

    @property
    def bev_labels(self) -> np.ndarray:
        return self._bev_maps[1]

    @property
    def bev_camera(self) -> Camera:
        self._need_bev()
        return self.camera

    def pixel_to_point(self, y: float, x: float) -> pixels.SeedPoint:
        """BEV pixel (y, x) in 0..1000 -> the cloud point it lands on (as for scenes)."""
        return pixels.pixel_to_point(
            y, x, self.bev_camera, self.bev_depth, self.bev_labels, self.points, self.labels
        )

    def point_to_pixel(self, p: np.ndarray) -> np.ndarray:
        return pixels.point_to_pixel(p, self.bev_camera)


def _normals(pts: np.ndarray, view: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    if len(pts) < 3:  # too few for a plane: face the viewpoint, flat
        n = view - pts
        return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12), np.zeros(len(pts))
    return pca_normals_curvature(pts, k=min(k, len(pts)), viewpoints=view)


def _split_sample(
    on_table: np.ndarray, pts: np.ndarray, n: int, table_fraction: float, seed: int
) -> np.ndarray:
    """FPS indices: ``round(table_fraction * n)`` among table points, the rest among the
    others; a side with too few points is topped up by the other (as for generated scenes)."""
    tab, obj = np.flatnonzero(on_table), np.flatnonzero(~on_table)
    n_tab = min(len(tab), int(round(table_fraction * n)))
    n_obj = min(len(obj), n - n_tab)
    n_tab = min(len(tab), n - n_obj)
    picks = [
        s[farthest_point_sample(pts[s], m, seed=seed)]
        for s, m in ((tab, n_tab), (obj, n_obj))
        if m > 0
    ]
    return np.sort(np.concatenate(picks))


def voxel_thin(points: np.ndarray, max_points: int, size: float = 0.002) -> np.ndarray:
    """Indices of one point per voxel (the first), the voxel grown by 1.5x from ``size`` (m)
    until at most ``max_points`` remain: linear time, where farthest-point sampling of a
    depth image's 10^5-10^6 points would take minutes."""
    while True:
        keys = np.floor(points / size).astype(np.int64)
        _, first = np.unique(keys, axis=0, return_index=True)
        if len(first) <= max_points:
            return np.sort(first)
        size *= 1.5


def check_scale(pts: np.ndarray, cfg: CloudConfig, name: str = "cloud") -> None:
    """Refuse a cloud whose size is implausible for a table scene in metres, naming the
    likely unit and the flag that fixes it."""
    lo, hi = np.percentile(pts, [1, 99], axis=0)
    extent = float(np.max(hi - lo))
    if extent > cfg.max_extent:
        fits = [(abs(np.log(extent * f)), u) for u, f in (("mm", 1e-3), ("cm", 1e-2))]
        fits = [(d, u) for d, u in fits if cfg.min_extent <= extent * UNITS[u] <= cfg.max_extent]
        guess = min(fits)[1] if fits else None  # the unit that makes it nearest a metre
        hint = (
            f"if it is in {guess}, pass --units {guess} (units={guess!r}: CloudConfig in "
            "Python, the request's field in serve)"
            if guess
            else "crop it to the table"
        )
        given = "" if cfg.units == "m" else f" (read as {cfg.units})"
        raise SeededGraspError(
            f"{name} spans {extent:.3g} m{given}, more than {cfg.max_extent:g} m (a table "
            f"scene is about a metre across): {hint}"
        )
    if extent < cfg.min_extent:
        raise SeededGraspError(
            f"{name} spans only {1000 * extent:.3g} mm (under {1000 * cfg.min_extent:g} mm): "
            "give coordinates in metres (or --units cm / mm to scale them)"
        )


BELOW_TABLE = 0.03
"""Points more than this (m) below the table are dropped (a floor, a wall's foot); their
share of the input counts against ``max_below_share``."""

TABLE_SOURCES = {
    "found": (
        "found",
        "crop the cloud to the table and what stands on it, with z up (or give --table-z)",
    ),
    "found-request": (
        "found",
        "crop the cloud to the table and what stands on it, with z up (or give the "
        "request's table_z)",
    ),
    "cli": ("given as --table-z", "check --table-z (the table top's height in the cloud's frame)"),
    "request": ("given as the request's table_z", "check the request's table_z"),
    "ransac": (
        "of the RANSAC table frame",
        "the depth image's largest plane was taken for the table; give --extrinsics (the "
        "camera pose in a z-up base frame) and, if needed, --table-z",
    ),
}
"""Where a cloud's table height came from: (how the messages name it, the fix they give)."""


def table_words(cfg: CloudConfig, source: str | None) -> tuple[str, str]:
    """(how, fix) for messages about the table: ``source`` a key of TABLE_SOURCES, or None
    for "found" when the table was estimated and "cli" when ``cfg.table_z`` was set."""
    key = source or ("cli" if cfg.table_z is not None else "found")
    if key not in TABLE_SOURCES:
        raise ValueError(f"unknown table source {key!r}; valid: {', '.join(TABLE_SOURCES)}")
    return TABLE_SOURCES[key]


def check_table(
    raw: np.ndarray, pts: np.ndarray, table_z: float, cfg: CloudConfig, name: str, source=None
) -> None:
    """Refuse a table that cannot be the one the objects stand on, naming what to fix:
    most of the input ``raw`` below it, or the thinned ``pts`` standing far above it."""
    how, fix = table_words(cfg, source)
    below = float(np.mean(raw[:, 2] < table_z - BELOW_TABLE))
    if below > cfg.max_below_share:
        raise SeededGraspError(
            f"{name}: {100 * below:.0f}% of its points lie over {100 * BELOW_TABLE:.0f} cm "
            f"below the table {how} at z = {table_z:.3f} m (a floor, a wall, or z not up): {fix}"
        )
    up = pts[pts[:, 2] >= table_z - BELOW_TABLE, 2] - table_z
    height = float(np.percentile(up, 95)) if len(up) else 0.0
    if height > cfg.max_object_height:
        raise SeededGraspError(
            f"{name}: 5% of its points stand over {height:.2f} m above the table {how} at "
            f"z = {table_z:.3f} m (objects on a table are under {cfg.max_object_height:g} m; "
            f"is that a floor below the table?): {fix}"
        )


def prepare_cloud(
    points: np.ndarray,
    cfg: CloudConfig | None = None,
    bev_rgb: np.ndarray | None = None,
    camera: Camera | None = None,
    path: Path | None = None,
    name: str = "cloud",
    table_source: str | None = None,
    viewpoint: np.ndarray | None = None,
) -> CloudScene:
    """Check the cloud; find the table (refused when no table can hold the objects: see
    :func:`check_table`) and drop what lies below it; PCA normals/curvature per side (table,
    objects) on the dense cloud, oriented toward the camera (else the table up and the
    objects outward: :func:`~seededgrasp.geometry.outward_normals_curvature`); FPS to
    ``num_points`` with the table share of generated scenes; object labels (see the module
    docstring). ``table_source``: where ``cfg.table_z`` came from, for the messages; ``viewpoint``
    (3,): where the cloud was seen from (a depth camera), when no ``camera`` is given."""
    cfg = cfg or CloudConfig()
    arr = np.asarray(points)
    if not np.issubdtype(arr.dtype, np.number):
        raise SeededGraspError(f"{name} must hold numbers, got dtype {arr.dtype}")
    pts = check_points(arr, name, min_points=MIN_POINTS) * UNITS[cfg.units]
    check_scale(pts, cfg, name)
    if (bev_rgb is None) != (camera is None):
        raise SeededGraspError(
            "a BEV image needs its camera and vice versa: pass both "
            "--bev-image and --camera, or neither"
        )
    if camera is not None:
        check(
            bev_rgb.shape[:2] == (camera.height, camera.width),
            "the camera's width/height must match the BEV image",
        )
    raw = pts
    if len(pts) > 2 * cfg.dense_points:  # a depth image: O(N) voxel thinning first
        pts = pts[voxel_thin(pts, cfg.dense_points)]
    if len(pts) > cfg.dense_points:
        pts = pts[farthest_point_sample(pts, cfg.dense_points, seed=cfg.seed)]
    # The table from every input point: thinning keeps a point per voxel, so a floor seen
    # past the table's edge (more area, fewer pixels) would outweigh the table.
    table_z = (
        estimate_table_z(raw, cfg.max_object_height) if cfg.table_z is None else float(cfg.table_z)
    )
    check_table(raw, pts, table_z, cfg, name, table_source)
    pts = pts[pts[:, 2] >= table_z - BELOW_TABLE]  # a floor seen past the table's edge
    on_table = pts[:, 2] <= table_z + cfg.table_band
    seen = camera is not None or viewpoint is not None
    if seen:
        eye = camera.position if camera is not None else np.asarray(viewpoint, np.float64)
        view = np.broadcast_to(eye, pts.shape)
    else:  # the table up; the objects outward (outward_normals_curvature)
        view = pts + np.array([0.0, 0.0, 1.0])
    normals, curvature = np.zeros_like(pts), np.zeros(len(pts))
    if on_table.any():
        normals[on_table], curvature[on_table] = _normals(
            pts[on_table], view[on_table], cfg.normal_k
        )
    objs = ~on_table
    if not seen and objs.sum() >= 3:
        normals[objs], curvature[objs] = outward_normals_curvature(
            pts[objs], cfg.normal_k, cfg.object_radius
        )
    elif objs.any():
        normals[objs], curvature[objs] = _normals(pts[objs], view[objs], cfg.normal_k)
    keep = _split_sample(on_table, pts, cfg.num_points, cfg.table_fraction, cfg.seed)
    pts, normals, curvature, on_table = pts[keep], normals[keep], curvature[keep], on_table[keep]
    above = int((~on_table).sum())
    if above < cfg.min_object_points:
        how, fix = table_words(cfg, table_source)
        raise SeededGraspError(
            f"{name}: only {above} of its {len(pts)} points stand above the table {how} at "
            f"z = {table_z:.3f} m: nothing on it to grasp (a segmented object alone, without "
            f"its table, is not enough): {fix}"
        )
    labels = object_labels(pts, on_table, cfg.object_radius)
    return CloudScene(pts, normals, curvature, labels, table_z, bev_rgb, camera, path)


def load_cloud(
    path: str | Path,
    cfg: CloudConfig | None = None,
    bev_image: str | Path | None = None,
    camera: str | Path | None = None,
) -> CloudScene:
    """:func:`prepare_cloud` on a ``.ply`` / ``.npy`` file, with an optional BEV image +
    camera JSON (see :func:`read_camera`)."""
    path = Path(path)
    raw = read_points(path)
    img = read_image(bev_image) if bev_image is not None else None
    cam = None
    if camera is not None:
        if img is None:
            raise SeededGraspError("a camera (--camera) needs the BEV image it took (--bev-image)")
        cam = read_camera(camera, img.shape[1], img.shape[0])
    return prepare_cloud(raw, cfg, img, cam, path, name=f"cloud {path.name}")
