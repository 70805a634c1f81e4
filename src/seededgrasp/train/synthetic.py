"""Procedural training data: boxes and cylinders on a table with analytic grasps.

Cheap stand-in for the real dataset so ``seededgrasp train --data synthetic`` works end to
end. Each scene is a deterministic function of (split, index, seed): 1-3 primitives on the
plane z = 0, a 2048-point cloud biased away from the table (25% table points), PCA normals
and curvature as the perception code computes them, and for every gripper a set of
top-down and tilted grasps whose joints close in proportion to the object's width.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from seededgrasp.dataset.source import NUM_SEEDS, SceneGrasps
from seededgrasp.errors import check
from seededgrasp.geometry import pca_normals_curvature
from seededgrasp.labels import TABLE
from seededgrasp.representation.spec import GRIPPER_NAMES, GripperSpec, gripper_spec
from seededgrasp.representation.vector import align_rotation
from seededgrasp.rng import rng_for


@dataclass(frozen=True)
class SyntheticConfig:
    """Size and look of the procedural scenes."""

    train_scenes: int = 256
    eval_scenes: int = 16
    points: int = 2048
    table_fraction: float = 0.25  # share of cloud points on the table
    table_half: float = 0.25  # table patch half-size, metres
    max_objects: int = 3
    palm_clearance: float = 0.03  # palm point distance from the surface along the approach
    yaws_per_object: int = 4  # grasp rolls about the approach per approach elevation

    def __post_init__(self) -> None:
        check(self.train_scenes >= 1 and self.eval_scenes >= 1, "synthetic scenes must be >= 1")
        check(self.points >= 64, "synthetic points must be >= 64")
        check(0.0 < self.table_fraction < 1.0, "synthetic table_fraction must be in (0, 1)")
        check(self.max_objects >= 1 and self.yaws_per_object >= 1, "synthetic counts must be >= 1")


def _box_surface(rng, size, n):
    """n points and outward normals on a box of full extents ``size`` centred at 0 (no bottom)."""
    sx, sy, sz = size
    areas = np.array([sy * sz, sy * sz, sx * sz, sx * sz, sx * sy])
    face = rng.choice(5, size=n, p=areas / areas.sum())
    u = rng.uniform(-0.5, 0.5, size=(n, 3)) * size
    normals = np.zeros((n, 3))
    for f, (axis, sign) in enumerate([(0, 1), (0, -1), (1, 1), (1, -1), (2, 1)]):
        sel = face == f
        u[sel, axis] = sign * size[axis] / 2
        normals[sel, axis] = sign
    return u, normals


def _cylinder_surface(rng, radius, height, n):
    side = 2 * np.pi * radius * height
    top = np.pi * radius**2
    on_top = rng.uniform(size=n) < top / (top + side)
    phi = rng.uniform(0, 2 * np.pi, n)
    r = np.where(on_top, radius * np.sqrt(rng.uniform(size=n)), radius)
    z = np.where(on_top, height / 2, rng.uniform(-height / 2, height / 2, n))
    pts = np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)
    normals = np.where(
        on_top[:, None], [0.0, 0.0, 1.0], np.stack([np.cos(phi), np.sin(phi), np.zeros(n)], axis=1)
    )
    return pts, normals


def _frame(approach: np.ndarray, closing: np.ndarray) -> np.ndarray:
    """Approach frame: z = approach, x = closing direction made orthogonal."""
    z = approach / np.linalg.norm(approach)
    x = closing - closing.dot(z) * z
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


def _joints(spec: GripperSpec, width: float) -> np.ndarray:
    """Analytic closure: Panda opens each finger to half the width, hands close more on thin objects."""
    lo, hi = spec.joint_limits[:, 0], spec.joint_limits[:, 1]
    if spec.name == "franka_panda":
        return np.clip(np.full(spec.num_joints, width / 2 + 0.005), lo, hi)
    c = float(np.clip(1.0 - width / 0.12, 0.1, 0.9))
    return np.clip(spec.open_joints + c * 0.6 * (hi - spec.open_joints), lo, hi)


class SyntheticSource:
    """A :class:`~seededgrasp.dataset.source.GraspSource` over procedural scenes."""

    def __init__(
        self,
        split: str = "train",
        seed: int = 0,
        cfg: SyntheticConfig | None = None,
        grippers: tuple[str, ...] = GRIPPER_NAMES,
    ) -> None:
        self.split, self.seed, self.cfg = split, seed, cfg or SyntheticConfig()
        self._grippers = list(grippers)
        n = self.cfg.train_scenes if split == "train" else self.cfg.eval_scenes
        self._scenes = [f"{split}-{i:05d}" for i in range(n)]

    def grippers(self) -> list[str]:
        return list(self._grippers)

    def scenes(self, gripper: str) -> list[str]:
        return self._scenes

    def objects(self, gripper: str, scene: str) -> list[str]:
        return [f"obj{i}" for i in range(len(self._scene(scene)["objects"]))]

    def grasps(self, gripper: str, scene: str, obj: str) -> SceneGrasps:
        return self._grasps(gripper, scene, int(obj[3:]))

    @functools.lru_cache(maxsize=512)  # noqa: B019 - sources live as long as the run
    def _scene(self, scene: str) -> dict:
        cfg = self.cfg
        rng = rng_for("synthetic-scene", self.seed, scene)
        n_obj = int(rng.integers(1, cfg.max_objects + 1))
        objects, centres = [], []
        while len(objects) < n_obj:
            xy = rng.uniform(-0.15, 0.15, 2)
            if any(np.linalg.norm(xy - c) < 0.12 for c in centres):
                if rng.uniform() < 0.1:
                    break
                continue
            yaw = rng.uniform(0, np.pi)
            if rng.uniform() < 0.5:
                size = np.array(
                    [rng.uniform(0.03, 0.08), rng.uniform(0.03, 0.09), rng.uniform(0.04, 0.15)]
                )
                objects.append(
                    {"kind": "box", "xy": xy, "yaw": yaw, "size": size, "height": size[2]}
                )
            else:
                r, h = rng.uniform(0.02, 0.045), rng.uniform(0.05, 0.18)
                objects.append({"kind": "cyl", "xy": xy, "yaw": yaw, "radius": r, "height": h})
            centres.append(xy)
        n_table = int(cfg.points * cfg.table_fraction)
        per_obj = np.full(len(objects), (cfg.points - n_table) // len(objects))
        per_obj[: (cfg.points - n_table) - per_obj.sum()] += 1
        pts = [np.c_[rng.uniform(-cfg.table_half, cfg.table_half, (n_table, 2)), np.zeros(n_table)]]
        nrm, label = [np.tile([0.0, 0.0, 1.0], (n_table, 1))], [np.full(n_table, TABLE)]
        for i, (o, n) in enumerate(zip(objects, per_obj, strict=True)):
            if o["kind"] == "box":
                p, q = _box_surface(rng, o["size"], n)
            else:
                p, q = _cylinder_surface(rng, o["radius"], o["height"], n)
            c, s = np.cos(o["yaw"]), np.sin(o["yaw"])
            rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
            o["rot"] = rz
            pts.append(p @ rz.T + np.r_[o["xy"], o["height"] / 2])
            nrm.append(q @ rz.T)
            label.append(np.full(n, i))
        pts, nrm = np.concatenate(pts), np.concatenate(nrm)
        normals, curvature = pca_normals_curvature(pts, k=16, viewpoints=pts + nrm)
        return {
            "objects": objects,
            "points": pts,
            "normals": normals,
            "curvature": curvature,
            "label": np.concatenate(label),
        }

    @functools.lru_cache(maxsize=2048)  # noqa: B019
    def _grasps(self, gripper: str, scene: str, index: int) -> SceneGrasps:
        sc, spec, cfg = self._scene(scene), gripper_spec(gripper), self.cfg
        o = sc["objects"][index]
        rng = rng_for("synthetic-grasps", self.seed, scene, index, gripper)
        top = np.r_[o["xy"], o["height"]]
        palms, rots, joints = [], [], []
        align_t = align_rotation(spec.approach_axis).T
        for k in range(cfg.yaws_per_object):
            if o["kind"] == "box":  # close across the narrower horizontal side, top-down
                axis = 0 if o["size"][0] <= o["size"][1] else 1
                closing, width = o["rot"][:, axis], o["size"][axis]
                closing = closing if k % 2 == 0 else -closing
                approach = np.array([0.0, 0.0, -1.0])
                palm = top - approach * cfg.palm_clearance
            else:  # top-down or tilted 45 degrees toward the axis
                az = rng.uniform(0, 2 * np.pi)
                horiz = np.array([np.cos(az), np.sin(az), 0.0])
                width = 2 * o["radius"]
                if k % 2 == 0:
                    approach, closing = np.array([0.0, 0.0, -1.0]), horiz
                    palm = top - approach * cfg.palm_clearance
                else:
                    el = np.pi / 4
                    approach = np.cos(el) * horiz + np.array([0, 0, -np.sin(el)])
                    target = top - np.array([0, 0, 0.02])
                    s_hit = min(o["radius"] / np.cos(el), 0.02 / np.sin(el))
                    palm = target - approach * (s_hit + cfg.palm_clearance)
                    closing = np.cross(approach, [0.0, 0.0, 1.0])
            palms.append(palm)
            rots.append(_frame(approach, closing) @ align_t)
            joints.append(_joints(spec, width))
        palms = np.asarray(palms)
        obj_idx = np.flatnonzero(sc["label"] == index)
        d = np.linalg.norm(sc["points"][obj_idx][None] - palms[:, None], axis=-1)  # (M, n_obj)
        seeds = obj_idx[np.argsort(d, axis=1)[:, :NUM_SEEDS]]
        return SceneGrasps(
            gripper,
            sc["points"],
            sc["normals"],
            sc["curvature"],
            palms,
            np.asarray(rots),
            np.asarray(joints),
            seeds,
        )
