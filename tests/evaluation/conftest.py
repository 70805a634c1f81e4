"""A small real dataset folder, made once per session in a few seconds: three procedural
scenes (two eval, one train) with hand-made top-down Panda grasps as the in-scene ground
truth, and mid-air shards of the train scene's objects (for the retrieval baseline)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from eval_helpers import three_kinds, top_down

from seededgrasp.dataset import schema
from seededgrasp.dataset.store import write_shard
from seededgrasp.evaluation import runner
from seededgrasp.evaluation.config import EvalConfig
from seededgrasp.evaluation.policies import ModelPolicy
from seededgrasp.grippers import load
from seededgrasp.scenes import load as load_scene
from seededgrasp.scenes.scene import Scene
from shared_helpers import procedural_scenes, tiny_checkpoint

GRIPPER = "franka_panda"


def _mat(quat) -> np.ndarray:
    from seededgrasp.geometry import quat_to_matrix

    return quat_to_matrix(np.asarray(quat))


def scene_grasps(scene: Scene) -> dict[str, np.ndarray]:
    """Two top-down grasps per object (yaw 0 and 90 deg), palm 3 cm above its top point."""
    g = load(GRIPPER)
    cols: dict[str, list] = {k: [] for k in schema.INSCENE_FIELDS}
    for obj in scene.objects:
        on = np.flatnonzero(scene.labels == obj.label)
        if len(on) < 8:
            continue
        pts = scene.points[on].astype(np.float64)
        for yaw in (0.0, np.pi / 2):
            base = top_down(g, pts[:, :2].mean(0), pts[:, 2].max() + 0.03)
            c, s = np.cos(yaw), np.sin(yaw)
            R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]) @ _mat(base.quat)
            q = np.zeros(4)
            import mujoco

            mujoco.mju_mat2Quat(q, R.ravel())
            d = np.linalg.norm(pts - base.palm_pos, axis=1)
            cols["object_index"].append(obj.label)
            cols["palm_pos"].append(base.palm_pos)
            cols["quat"].append(q)
            cols["joints"].append(g.open_joints)
            cols["approach_angle"].append(np.pi / 2)
            cols["min_link_height"].append(0.01)
            cols["max_penetration"].append(0.0)
            cols["seeds"].append(on[np.argsort(d)[:8]])
    return {k: np.asarray(v) for k, v in cols.items()}


def _midair(scene: Scene, gt: dict[str, np.ndarray]) -> dict[str, dict[str, np.ndarray]]:
    """The in-scene grasps expressed in their object's frame, as passing mid-air grasps."""
    from seededgrasp.geometry import matrix_to_quat

    g = load(GRIPPER)
    out: dict[str, dict[str, list]] = {}
    for k, palm, q, j in zip(
        gt["object_index"], gt["palm_pos"], gt["quat"], gt["joints"], strict=True
    ):
        R = _mat(q)
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, palm - R @ g.palm_point
        local = np.linalg.inv(scene.objects[k].pose) @ T
        d = out.setdefault(scene.objects[k].id, {"pose": [], "joints": []})
        d["pose"].append(np.r_[local[:3, 3], matrix_to_quat(local[:3, :3])])
        d["joints"].append(j)
    return {
        oid: {
            "pose": np.asarray(v["pose"]),
            "joints": np.asarray(v["joints"]),
            "axis_pass": np.ones((len(v["pose"]), 6), bool),
            "passed": np.ones(len(v["pose"]), bool),
        }
        for oid, v in out.items()
    }


@pytest.fixture(scope="session")
def mini_data(tmp_path_factory) -> Path:
    made = tmp_path_factory.mktemp("mini_scenes")
    procedural_scenes(made, 3, 11, (2, 3))
    root = tmp_path_factory.mktemp("mini") / "data"
    placement = {"eval": ["scene_00000", "scene_00001"], "train": ["scene_00002"]}
    seen: list[str] = []
    for split, names in placement.items():
        for i, name in enumerate(names):
            dst = root / schema.scene_path(split, f"scene_{i:05d}")
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(made / f"{name}.npz", dst)
            scene = load_scene(dst)
            gt = scene_grasps(scene)
            write_shard(
                root,
                schema.inscene_path(GRIPPER, split, f"scene_{i:05d}"),
                "inscene",
                f"{GRIPPER}/{split}/scene_{i:05d}",
                gt,
            )
            if split == "train":
                seen = sorted({o.id for o in scene.objects})
                for oid, arrays in _midair(scene, gt).items():
                    write_shard(
                        root, schema.midair_path(GRIPPER, oid), "midair", f"{GRIPPER}/{oid}", arrays
                    )
    (root / schema.DATASET_FILE).write_text(
        json.dumps(
            {
                "format_version": schema.FORMAT_VERSION,
                "recipe": "test",
                "grippers": [GRIPPER],
                "splits": {
                    "train": {"object_set": "procedural", "object_ids": seen, "scenes": 1},
                    "eval": {"object_set": "procedural", "object_ids": [], "scenes": 2},
                },
            }
        )
    )
    return root


@pytest.fixture
def mini_copy(mini_data, tmp_path) -> Path:
    dst = tmp_path / "data"
    shutil.copytree(mini_data, dst)
    return dst


@pytest.fixture(scope="module")
def labelled(mini_data, tmp_path_factory):
    """An every-sample eval folder (4 samples per trial, 3 trials per eval scene) of a tiny
    generator whose samples are :func:`three_kinds`: (checkpoint, folder)."""
    root = tmp_path_factory.mktemp("vlabels")
    ckpt = tiny_checkpoint(root / "gen.pt")
    out = root / "labels"
    cfg = EvalConfig(
        data=mini_data,
        out=out,
        policy="model",
        checkpoint=ckpt,
        split="eval",
        trials_per_scene=3,
        samples=4,
        every_sample=True,
    )
    runner.evaluate(cfg, policy=ModelPolicy(three_kinds, 4), progress=False)
    return ckpt, out
