"""A loaded scene: the model's cloud, the BEV image, cameras, objects, and the MuJoCo world.

``load(path)`` validates the file (see :mod:`seededgrasp.scenes.format`). The BEV mapping
uses the VLM convention (pixel (y, x) normalised to 0..1000, see
:mod:`seededgrasp.perception.pixels`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import mujoco
import numpy as np
from scipy.spatial import cKDTree

from seededgrasp.errors import SeededGraspError
from seededgrasp.labels import TABLE
from seededgrasp.perception import pixels
from seededgrasp.perception.cameras import BEV_NAME, VIEW_NAMES, Camera
from seededgrasp.scenes.format import read_scene
from seededgrasp.sim import SimSettings


@dataclass(frozen=True)
class SceneObject:
    """One object of a scene: ``label`` is its index in ``Scene.objects`` and in ``labels``."""

    label: int
    id: str
    name: str
    description: str
    rgb: tuple[float, float, float]
    pos: np.ndarray  # (3,) body origin in the world
    quat: np.ndarray  # (4,) w x y z
    pose: np.ndarray  # (4, 4) object frame -> world


class Scene:
    """A validated scene file. Arrays are numpy; see docs/scenes.md for every field."""

    def __init__(self, arrays: dict[str, np.ndarray], meta: dict, path: Path | None = None) -> None:
        self.path = path
        self.meta = meta
        self.points: np.ndarray = arrays["points"]
        self.normals: np.ndarray = arrays["normals"]
        self.curvature: np.ndarray = arrays["curvature"]
        self.labels: np.ndarray = arrays["labels"]
        self.point_view: np.ndarray = arrays["point_view"]
        self.bev_rgb: np.ndarray = arrays["bev_rgb"]
        self.bev_depth: np.ndarray = arrays["bev_depth"]
        self.bev_labels: np.ndarray = arrays["bev_labels"]
        self.view_rgb: np.ndarray = arrays["view_rgb"]
        self.seed: int = int(meta["seed"])
        self.index: int = int(meta["index"])
        self.table_plane = np.asarray(meta["table"]["plane"], np.float64)  # n . p + d = 0
        self.cameras: list[Camera] = [
            Camera(
                c["name"], int(c["width"]), int(c["height"]), arrays["cam_K"][i], arrays["cam_T"][i]
            )
            for i, c in enumerate(meta["cameras"])
        ]
        self.objects: list[SceneObject] = [
            SceneObject(
                i,
                o["id"],
                o["name"],
                o["description"],
                tuple(o["rgb"]),
                np.asarray(o["pos"], np.float64),
                np.asarray(o["quat"], np.float64),
                arrays["object_poses"][i],
            )
            for i, o in enumerate(meta["objects"])
        ]

    def __repr__(self) -> str:
        names = ", ".join(o.name for o in self.objects)
        return f"Scene(index={self.index}, seed={self.seed}, objects=[{names}])"

    @property
    def bev_camera(self) -> Camera:
        return next(c for c in self.cameras if c.name == BEV_NAME)

    @property
    def side_cameras(self) -> list[Camera]:
        return [c for c in self.cameras if c.name in VIEW_NAMES]

    @cached_property
    def _tree(self) -> cKDTree:
        return cKDTree(self.points)

    def object_of(self, label: int) -> SceneObject | None:
        """The object with ``label``, or None for the table."""
        return None if label == TABLE else self.objects[label]

    def pixel_to_point(self, y: float, x: float) -> pixels.SeedPoint:
        """BEV pixel (y, x) in 0..1000 -> the cloud point it lands on and its label."""
        return pixels.pixel_to_point(
            y,
            x,
            self.bev_camera,
            self.bev_depth,
            self.bev_labels,
            self.points,
            self.labels,
            self._tree,
        )

    def point_to_pixel(self, p: np.ndarray) -> np.ndarray:
        """World point(s) (3,) or (N, 3) -> BEV pixel (y, x) in 0..1000."""
        return pixels.point_to_pixel(p, self.bev_camera)

    def object_set(self):
        """The object set this scene was made from (by name or folder, as recorded)."""
        from seededgrasp.objects import load_set

        return load_set(self.meta["object_set"])

    def build_world(
        self, settings: SimSettings | None = None, cameras: bool = False, objects=None
    ) -> mujoco.MjSpec:
        """The scene's MuJoCo world: table plus every object at its final pose (bodies
        ``obj0..``), with the contact settings it settled in; ``cameras`` adds the five."""
        from seededgrasp.perception.cameras import CameraLayout, add_cameras
        from seededgrasp.scenes.drop import build_world

        cfg = self.meta.get("config", {})
        if settings is None:
            settings = SimSettings(**_tuples(cfg.get("sim", {})))
        objects = objects if objects is not None else self.object_set()
        missing = [o.id for o in self.objects if o.id not in objects]
        if missing:
            raise SeededGraspError(
                f"object set {self.meta['object_set']!r} lacks {', '.join(missing)}; "
                "pass the set the scene was made from"
            )
        rolling = float(cfg.get("drop", {}).get("rolling_friction", 0.0))
        spec = build_world(
            objects,
            [o.id for o in self.objects],
            np.stack([o.pos for o in self.objects]),
            np.stack([o.quat for o in self.objects]),
            settings,
            rolling,
        )
        if cameras:
            add_cameras(spec, CameraLayout(**_tuples(cfg.get("cameras", {}))))
        return spec


def _tuples(d: dict) -> dict:
    return {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}


def load(path: str | os.PathLike[str]) -> Scene:
    """Load and validate one scene file."""
    arrays, meta = read_scene(path)
    return Scene(arrays, meta, Path(path))
