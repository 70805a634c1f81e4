"""The scene cameras: four RGB-D views at the cardinal directions and one bird's-eye view.

A :class:`Camera` holds pinhole intrinsics ``K`` (pixel centres at integer coordinates) and
the camera-to-world pose in the OpenCV convention (x right, y down, z forward), so
``project``/``unproject`` are the textbook formulas. The same numbers are written into the
MuJoCo model (``add_cameras``) and read back from it (``cameras_from_model``), so what is
stored is what was rendered.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from seededgrasp.errors import check

# MuJoCo cameras look along -z with y up; OpenCV looks along +z with y down.
_MJ_TO_CV = np.diag([1.0, -1.0, -1.0])

VIEW_NAMES = ("north", "east", "south", "west")
BEV_NAME = "bev"


@dataclass
class CameraLayout:
    """Where the cameras are and their image sizes (all lengths in metres, angles in degrees).

    The four side cameras sit at ``side_distance`` from the table centre (horizontally) and
    ``side_height`` above it, looking at ``target``; the BEV camera looks straight down from
    ``bev_height`` with a field of view covering ``bev_span`` metres of table.
    """

    side_distance: float = 0.55
    side_height: float = 0.45
    side_fovy: float = 45.0
    side_width: int = 320
    side_height_px: int = 240
    target: tuple[float, float, float] = (0.0, 0.0, 0.03)
    bev_height: float = 1.0
    bev_span: float = 0.8
    bev_size: int = 512

    def __post_init__(self) -> None:
        check(
            self.side_distance > 0 and self.side_height > 0,
            "camera side_distance and side_height must be positive",
        )
        check(
            5.0 <= self.side_fovy <= 120.0,
            f"side_fovy must be in [5, 120] deg, got {self.side_fovy}",
        )
        check(
            16 <= self.side_width <= 1280 and 16 <= self.side_height_px <= 960,
            "side camera size must be within 16..1280 x 16..960 pixels",
        )
        check(
            16 <= self.bev_size <= 960, f"bev_size must be in 16..960 pixels, got {self.bev_size}"
        )
        check(
            self.bev_height > 0.1 and self.bev_span > 0,
            "bev_height must be > 0.1 m and bev_span > 0",
        )

    @property
    def bev_fovy(self) -> float:
        return math.degrees(2 * math.atan(self.bev_span / 2 / self.bev_height))


@dataclass
class Camera:
    """A pinhole camera: ``K`` (3, 3), ``T_world_cam`` (4, 4, OpenCV axes), image size."""

    name: str
    width: int
    height: int
    K: np.ndarray
    T_world_cam: np.ndarray = field(repr=False)

    @property
    def position(self) -> np.ndarray:
        return self.T_world_cam[:3, 3]

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World points (N, 3) -> pixel coordinates (N, 2) as (row, col) floats and depth (N,)."""
        T_cam_world = np.linalg.inv(self.T_world_cam)
        p = np.asarray(points, np.float64) @ T_cam_world[:3, :3].T + T_cam_world[:3, 3]
        z = p[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            col = self.K[0, 0] * p[:, 0] / z + self.K[0, 2]
            row = self.K[1, 1] * p[:, 1] / z + self.K[1, 2]
        return np.stack([row, col], axis=1), z

    def unproject(self, rows: np.ndarray, cols: np.ndarray, depth: np.ndarray) -> np.ndarray:
        """Pixel (row, col) coordinates with z-depth -> world points (N, 3)."""
        rows, cols, depth = (np.asarray(a, np.float64).reshape(-1) for a in (rows, cols, depth))
        x = (cols - self.K[0, 2]) / self.K[0, 0] * depth
        y = (rows - self.K[1, 2]) / self.K[1, 1] * depth
        p = np.stack([x, y, depth], axis=1)
        return p @ self.T_world_cam[:3, :3].T + self.T_world_cam[:3, 3]


def intrinsics(width: int, height: int, fovy_deg: float) -> np.ndarray:
    """MuJoCo's pinhole model: vertical field of view, square pixels, centred principal point."""
    f = (height / 2) / math.tan(math.radians(fovy_deg) / 2)
    return np.array([[f, 0.0, (width - 1) / 2], [0.0, f, (height - 1) / 2], [0.0, 0.0, 1.0]])


def _look_at_xyaxes(pos: np.ndarray, target: np.ndarray) -> list[float]:
    forward = target - pos
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    if np.linalg.norm(right) < 1e-9:  # looking straight down: image right = +x, up = +y
        return [1.0, 0.0, 0.0, 0.0, 1.0, 0.0]
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    return [*right.tolist(), *up.tolist()]


def camera_specs(
    layout: CameraLayout,
) -> list[tuple[str, np.ndarray, list[float], float, int, int]]:
    """(name, pos, xyaxes, fovy, width, height) for the four side cameras and the BEV camera.

    North looks from +y towards the centre, east from +x, south from -y, west from -x.
    """
    target = np.asarray(layout.target, np.float64)
    out = []
    d, h = layout.side_distance, layout.side_height
    for name, (dx, dy) in zip(VIEW_NAMES, [(0, 1), (1, 0), (0, -1), (-1, 0)], strict=True):
        pos = np.array([dx * d, dy * d, h])
        out.append(
            (
                name,
                pos,
                _look_at_xyaxes(pos, target),
                layout.side_fovy,
                layout.side_width,
                layout.side_height_px,
            )
        )
    bev_pos = np.array([target[0], target[1], layout.bev_height])
    out.append(
        (
            BEV_NAME,
            bev_pos,
            [1.0, 0.0, 0.0, 0.0, 1.0, 0.0],
            layout.bev_fovy,
            layout.bev_size,
            layout.bev_size,
        )
    )
    return out


def add_cameras(spec: mujoco.MjSpec, layout: CameraLayout) -> None:
    """Add the five fixed cameras to ``spec`` (names ``cam_<view>``)."""
    for name, pos, xyaxes, fovy, width, height in camera_specs(layout):
        cam = spec.worldbody.add_camera(name=f"cam_{name}", pos=pos.tolist(), fovy=fovy)
        cam.alt.type = mujoco.mjtOrientation.mjORIENTATION_XYAXES
        cam.alt.xyaxes = xyaxes
        cam.resolution = [width, height]
    # No multisampling: blended edge pixels would carry mixed segmentation ids and depths.
    spec.visual.quality.offsamples = 0
    g = spec.visual.global_
    g.offwidth = max(g.offwidth, layout.side_width, layout.bev_size)
    g.offheight = max(g.offheight, layout.side_height_px, layout.bev_size)


def cameras_from_model(model: mujoco.MjModel, data: mujoco.MjData) -> list[Camera]:
    """The five cameras as compiled (after ``mj_forward``), in the order of ``VIEW_NAMES`` + BEV."""
    cams = []
    for name in (*VIEW_NAMES, BEV_NAME):
        cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, f"cam_{name}")
        check(cid >= 0, f"the model has no camera cam_{name}; build it with add_cameras")
        width, height = (int(v) for v in model.cam_resolution[cid])
        T = np.eye(4)
        T[:3, :3] = data.cam_xmat[cid].reshape(3, 3) @ _MJ_TO_CV
        T[:3, 3] = data.cam_xpos[cid]
        cams.append(
            Camera(name, width, height, intrinsics(width, height, float(model.cam_fovy[cid])), T)
        )
    return cams
