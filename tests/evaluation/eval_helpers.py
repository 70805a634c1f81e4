"""Small worlds for the evaluation tests: boxes placed on the table without a drop."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from seededgrasp.grasps.world import Grasp
from seededgrasp.objects import load_set
from seededgrasp.representation.vector import align_rotation
from seededgrasp.scenes.drop import build_world
from seededgrasp.sim import SimSettings

BOX = "p01_red_box"  # 6 x 5 x 10 cm (half sizes 0.03, 0.025, 0.05), upright: top at z = 0.10


@dataclass
class _Obj:
    id: str
    label: int
    name: str


class BoxScene:
    """What :class:`HandWorld` needs from a scene: objects with ids and ``build_world``."""

    def __init__(self, positions, ids=None) -> None:
        self.pos = np.asarray(positions, np.float64).reshape(-1, 3)
        self.ids = list(ids or [BOX] * len(self.pos))
        self.quat = np.tile([1.0, 0, 0, 0], (len(self.pos), 1))
        self.objects = [_Obj(i, k, i) for k, i in enumerate(self.ids)]

    def build_world(self, objects=None):
        return build_world(
            load_set("procedural"), self.ids, self.pos, self.quat, SimSettings(), 0.002
        )


def top_down(gripper, xy, palm_height, joints=None) -> Grasp:
    """A grasp whose approach axis points straight down, palm point at ``palm_height``."""
    R = np.diag([1.0, -1.0, -1.0]) @ align_rotation(gripper.approach_axis).T
    j = gripper.open_joints if joints is None else joints
    return Grasp.from_rotation([xy[0], xy[1], palm_height], R, j)


def three_kinds(scene, seed_index, gripper, k, seed):
    """Four grasps: far above the target (no contact), sunk into the bare table, two top-down
    grasps over the target (the data's own kind, which lift in this fixture)."""
    from scipy.spatial import cKDTree

    from seededgrasp.grippers import load
    from seededgrasp.labels import TABLE

    g = load(gripper)
    label = int(scene.labels[seed_index])
    pts = scene.points[scene.labels == label].astype(np.float64)
    xy, top = pts[:, :2].mean(0), pts[:, 2].max()
    table = scene.points[scene.labels == TABLE].astype(np.float64)
    objs = scene.points[scene.labels != TABLE].astype(np.float64)
    free = table[np.argmax(cKDTree(objs[:, :2]).query(table[:, :2])[0]), :2]  # far from all
    return [
        top_down(g, xy, top + 0.5),
        top_down(g, free, -0.02),
        top_down(g, xy, top + 0.03),
        top_down(g, xy, top + 0.03),
    ][:k]
