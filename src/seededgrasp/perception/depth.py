"""A real camera's depth image as a cloud in a z-up table frame: files, back-projection, RANSAC.

What a robot gives: a depth image (16-bit PNG in millimetres, or a float ``.npy`` in
metres), pinhole intrinsics (a small JSON, or ROS ``camera_info`` / camera-calibration
YAML or JSON) and, optionally, the camera's pose in the robot base frame. The model works
in a frame with z up and the table below the objects, so :func:`camera_to_world` is either
that extrinsic pose (the base frame is the output frame) or, without one, a *table frame*
found by RANSAC on the cloud: z along the table normal (toward the camera), origin where the
optical axis meets the table, x along the camera's x axis laid onto the table. Camera axes
are OpenCV's (x right, y down, z forward), as in :mod:`seededgrasp.perception.cameras`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from seededgrasp.errors import SeededGraspError, check


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels (pixel centres at integer coordinates)."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int | None = None
    height: int | None = None

    def __post_init__(self) -> None:
        vals = np.array([self.fx, self.fy, self.cx, self.cy], float)
        check(np.isfinite(vals).all(), f"intrinsics must be finite numbers, got {vals.tolist()}")
        check(
            self.fx > 0 and self.fy > 0, f"fx and fy must be > 0 pixels, got {self.fx}, {self.fy}"
        )

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])


def _matrix9(v, where: str) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64)
    check(a.size == 9, f"{where}: a 3x3 camera matrix needs 9 numbers, got {a.size}")
    return a.reshape(3, 3)


def intrinsics_from_dict(d: dict, where: str = "intrinsics") -> Intrinsics:
    """``{fx, fy, cx, cy}``, ``{"K": 3x3 or 9}`` (ROS 1 camera_info), ``{"k": 9}`` (ROS 2)
    or ``{"camera_matrix": {"data": 9}}`` (camera_calibration YAML); width/height optional."""
    check(isinstance(d, dict), f"{where} must be a mapping (JSON object / YAML dict)")
    w = d.get("width", d.get("image_width"))
    h = d.get("height", d.get("image_height"))
    if all(k in d for k in ("fx", "fy", "cx", "cy")):
        vals = [d["fx"], d["fy"], d["cx"], d["cy"]]
    else:
        raw = d.get("K", d.get("k"))
        if raw is None and isinstance(d.get("camera_matrix"), dict):
            raw = d["camera_matrix"].get("data")
        if raw is None:
            raise SeededGraspError(
                f"{where} needs fx, fy, cx, cy, or a camera matrix 'K' / 'k' (ROS "
                "camera_info) / 'camera_matrix.data' (camera calibration YAML)"
            )
        K = _matrix9(raw, where)
        vals = [K[0, 0], K[1, 1], K[0, 2], K[1, 2]]
    try:
        fx, fy, cx, cy = (float(v) for v in vals)
    except (TypeError, ValueError):
        raise SeededGraspError(f"{where}: fx, fy, cx, cy must be numbers") from None
    return Intrinsics(fx, fy, cx, cy, None if w is None else int(w), None if h is None else int(h))


def _read_mapping(path: Path, what: str) -> object:
    if not path.is_file():
        raise SeededGraspError(f"no {what} file at {path}")
    try:
        text = path.read_text()
    except UnicodeDecodeError:
        raise SeededGraspError(
            f"{path} is not a text file; the {what} is a JSON or YAML file"
        ) from None
    try:
        if path.suffix.lower() in (".yaml", ".yml"):
            import yaml

            return yaml.safe_load(text)
        return json.loads(text)
    except Exception as exc:  # noqa: BLE001 - any parse error is the user's file
        raise SeededGraspError(
            f"{path} is not valid {'YAML' if path.suffix.lower() in ('.yaml', '.yml') else 'JSON'}"
            f" ({type(exc).__name__}: {' '.join(str(exc).split())[:160]})"
        ) from None


def _read_npy(path: Path) -> np.ndarray:
    """An ``.npy`` array (no pickle), or a one-line error naming the file."""
    from seededgrasp.io import read_npy

    return read_npy(path)


def read_intrinsics(path: str | Path) -> Intrinsics:
    """Intrinsics from a JSON or YAML file (see :func:`intrinsics_from_dict`)."""
    path = Path(path)
    return intrinsics_from_dict(_read_mapping(path, "intrinsics"), str(path))


def read_extrinsics(path: str | Path) -> np.ndarray:
    """The camera's pose in the robot base frame, 4x4 (base from camera): a ``.npy`` (4, 4),
    or JSON/YAML holding the matrix alone or under ``T_base_cam``."""
    path = Path(path)
    if path.suffix.lower() == ".npy":
        if not path.is_file():
            raise SeededGraspError(f"no extrinsics file at {path}")
        T = _read_npy(path)
    else:
        d = _read_mapping(path, "extrinsics")
        T = d.get("T_base_cam") if isinstance(d, dict) else d
    try:
        T = np.asarray(T, dtype=np.float64)
    except (TypeError, ValueError):
        raise SeededGraspError(f"{path}: the extrinsics must be a 4x4 matrix of numbers") from None
    check(T.shape == (4, 4) and np.isfinite(T).all(), f"{path}: extrinsics must be 4x4 and finite")
    R = T[:3, :3]
    check(
        np.allclose(R @ R.T, np.eye(3), atol=1e-4) and np.linalg.det(R) > 0,
        f"{path}: the extrinsics' 3x3 block is not a rotation (orthonormal, det +1)",
    )
    check(np.allclose(T[3], [0, 0, 0, 1]), f"{path}: the extrinsics' last row must be 0 0 0 1")
    return T


def read_depth(path: str | Path) -> np.ndarray:
    """Depth (H, W) in metres, NaN where there is no reading: a 16-bit PNG in millimetres
    (0 = none) or a float ``.npy`` in metres (<= 0 or non-finite = none)."""
    path = Path(path)
    if not path.is_file():
        raise SeededGraspError(f"no depth file at {path}")
    suffix = path.suffix.lower()
    if suffix == ".npy":
        d = _read_npy(path)
        check(
            d.ndim == 2 and np.issubdtype(d.dtype, np.floating),
            f"{path}: a depth .npy must be a 2-D float array in metres, got {d.dtype} {d.shape}",
        )
        d = d.astype(np.float64)
    elif suffix == ".png":
        from PIL import Image

        try:
            img = Image.open(path)
            d = np.asarray(img)
        except Exception as exc:  # noqa: BLE001 - unreadable image file
            raise SeededGraspError(
                f"{path} is not a readable PNG ({type(exc).__name__}: {exc})"
            ) from None
        check(
            d.ndim == 2 and d.dtype in (np.uint16, np.int32, np.uint32),
            f"{path}: a depth PNG must be single-channel 16-bit (millimetres), got mode "
            f"{img.mode}; save float depth as .npy in metres instead",
        )
        d = d.astype(np.float64) / 1000.0
    else:
        raise SeededGraspError(f"{path}: depth must be a 16-bit .png (mm) or a float .npy (m)")
    d[~np.isfinite(d) | (d <= 0)] = np.nan
    return d


def backproject(
    depth: np.ndarray,
    intr: Intrinsics,
    mask: np.ndarray | None = None,
    min_depth: float = 0.1,
    max_depth: float = 3.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Camera-frame points (N, 3) of the valid pixels and their (N, 2) (row, col)."""
    check(depth.ndim == 2, f"depth must be (H, W), got {depth.shape}")
    h, w = depth.shape
    if intr.width is not None and intr.height is not None:
        check(
            (intr.width, intr.height) == (w, h),
            f"the intrinsics are for {intr.width}x{intr.height} images, the depth is {w}x{h}",
        )
    rows, cols = np.mgrid[0:h, 0:w]
    ok = np.isfinite(depth) & (depth >= min_depth) & (depth <= max_depth)
    if mask is not None:
        check(mask.shape == depth.shape, f"the mask is {mask.shape}, the depth {depth.shape}")
        ok &= mask
    z = depth[ok]
    x = (cols[ok] - intr.cx) / intr.fx * z
    y = (rows[ok] - intr.cy) / intr.fy * z
    return np.stack([x, y, z], axis=1), np.stack([rows[ok], cols[ok]], axis=1)


def fit_plane(
    points: np.ndarray, seed: int = 0, iterations: int = 300, tolerance: float = 0.005
) -> tuple[np.ndarray, float, np.ndarray]:
    """RANSAC plane ``n . p + d = 0`` with the most points within ``tolerance`` (m), refit
    by least squares on them; returns the unit normal, d and the inlier mask."""
    pts = np.asarray(points, np.float64)
    check(len(pts) >= 3, "a plane needs at least 3 points")
    rng = np.random.default_rng(seed)
    best, best_count = None, -1
    for _ in range(iterations):
        a, b, c = pts[rng.choice(len(pts), 3, replace=False)]
        n = np.cross(b - a, c - a)
        norm = np.linalg.norm(n)
        if norm < 1e-12:
            continue
        n /= norm
        inl = np.abs(pts @ n - n @ a) <= tolerance
        if inl.sum() > best_count:
            best, best_count = inl, int(inl.sum())
    check(best is not None, "no plane found: the points are collinear")
    sel = pts[best]
    centre = sel.mean(axis=0)
    n = np.linalg.svd(sel - centre, full_matrices=False)[2][-1]
    d = -float(n @ centre)
    inliers = np.abs(pts @ n + d) <= tolerance
    return n, d, inliers


def table_frame(normal: np.ndarray, d: float) -> np.ndarray:
    """4x4 table-from-camera transform for the plane ``n . p + d = 0`` in camera coordinates:
    z = the plane normal turned toward the camera, origin = where the optical axis meets
    the plane (the point under the camera if it looks parallel), x = camera x on the plane."""
    n = np.asarray(normal, np.float64) / np.linalg.norm(normal)
    if d < 0:  # the camera (origin) must be on the +n side: n . 0 + d > 0
        n, d = -n, -d
    check(d > 1e-6, "the camera lies on the table plane; give --extrinsics instead")
    axis = np.array([0.0, 0.0, 1.0])
    denom = n @ axis
    origin = -d / denom * axis if abs(denom) > 1e-3 else -d * n  # camera-frame point
    x = np.array([1.0, 0.0, 0.0]) - n[0] * n
    if np.linalg.norm(x) < 1e-6:
        x = np.array([0.0, 1.0, 0.0]) - n[1] * n
    x /= np.linalg.norm(x)
    y = np.cross(n, x)
    R_cam_table = np.stack([x, y, n], axis=1)  # table axes in camera coordinates
    T = np.eye(4)
    T[:3, :3] = R_cam_table.T
    T[:3, 3] = -R_cam_table.T @ origin
    return T


def transform(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    return points @ T[:3, :3].T + T[:3, 3]


@dataclass
class DepthCloud:
    """A depth image turned into world points (N, 3), with the frame it is in."""

    points: np.ndarray
    pixels: np.ndarray  # (N, 2) row, col of each point in the depth image
    T_world_cam: np.ndarray  # 4x4 world (output frame) from camera
    frame: str  # "base" (the extrinsics' frame) or "table" (found by RANSAC)
    table_z: float | None  # the table height in the world frame when known (0 in "table")


def depth_cloud(
    depth: np.ndarray,
    intr: Intrinsics,
    T_base_cam: np.ndarray | None = None,
    min_depth: float = 0.1,
    max_depth: float = 3.0,
    seed: int = 0,
) -> DepthCloud:
    """World points of a depth image: in the base frame with ``T_base_cam``, else in the
    RANSAC table frame (z up, the table at z = 0)."""
    pts, px = backproject(depth, intr, None, min_depth, max_depth)
    check(
        len(pts) >= 100,
        f"only {len(pts)} depth pixels lie within {min_depth}..{max_depth} m; check the depth "
        "units (PNG in mm, .npy in m) and the range",
    )
    if T_base_cam is None:
        n, d, _ = fit_plane(pts, seed)
        T, frame, table_z = table_frame(n, d), "table", 0.0
    else:
        T, frame, table_z = np.asarray(T_base_cam, np.float64), "base", None
    return DepthCloud(transform(T, pts), px, T, frame, table_z)


def read_mask(path: str | Path, shape: tuple[int, int], mask_id: int | None) -> np.ndarray:
    """A (H, W) bool target mask from a segmentation PNG/.npy: pixels equal to ``mask_id``,
    or every non-zero pixel when no id is given."""
    path = Path(path)
    if not path.is_file():
        raise SeededGraspError(f"no mask file at {path}")
    if path.suffix.lower() == ".npy":
        m = _read_npy(path)
    else:
        from PIL import Image

        try:
            m = np.asarray(Image.open(path))
        except Exception as exc:  # noqa: BLE001 - unreadable image file
            raise SeededGraspError(
                f"{path} is not a readable image ({type(exc).__name__}: {exc})"
            ) from None
    check(m.shape[:2] == tuple(shape) and m.ndim == 2, f"{path}: mask {m.shape}, depth {shape}")
    sel = m != 0 if mask_id is None else m == mask_id
    check(
        sel.any(),
        f"{path}: no pixel has id {mask_id}" if mask_id is not None else f"{path} is empty",
    )
    return sel
