"""Stand-in task functions for the dataset tests (never used by the shipped recipes).

They make cheap, deterministic arrays from ``ctx.rng`` in the layout the real tasks (issue
4's synthesis/transfer) produce. Marker files in the dataset folder make them misbehave:
``KILL`` (a task key per line: that task's worker calls ``os._exit``) and ``FAIL`` (that
task raises).
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np

from seededgrasp.dataset import schema
from seededgrasp.dataset.recipes import Recipe, TaskFunctions
from seededgrasp.io import atomic_path

JOINTS = {"franka_panda": 2, "robotiq_3finger": 11, "allegro": 16}
CLOUD = 64  # points per stand-in scene cloud
HERE = "dataset_helpers"


def _marked(ctx, name: str) -> bool:
    f = ctx.root / name
    return f.is_file() and ctx.task.key in f.read_text().split()


def _misbehave(ctx) -> None:
    if _marked(ctx, "KILL"):
        os._exit(3)
    if _marked(ctx, "FAIL"):
        raise RuntimeError(f"stand-in failure for {ctx.task.key}")


def standin_scene(task, ctx) -> None:
    _misbehave(ctx)
    p = task.params
    rng = ctx.rng
    n = int(rng.integers(p["min_objects"], p["max_objects"] + 1))
    ids = rng.choice(np.array(p["object_ids"]), size=n, replace=True)
    poses = np.zeros((n, 7))
    poses[:, :2] = rng.uniform(-0.2, 0.2, (n, 2))
    poses[:, 3] = 1.0
    points = rng.uniform(-0.3, 0.3, (CLOUD, 3)).astype(np.float32)
    labels = rng.integers(-1, n, CLOUD).astype(np.int16)
    normals = np.tile(np.float32([0, 0, 1]), (CLOUD, 1))
    with atomic_path(ctx.output_path) as tmp, open(tmp, "wb") as fh:
        np.savez(
            fh,
            object_ids=ids,
            poses=poses,
            points=points,
            labels=labels,
            normals=normals,
            curvature=np.zeros(CLOUD, np.float32),
        )


def load_standin_scene(path):
    """What the reader needs from a scene, for stand-in scene files."""
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


def scene_loader(path):
    """Stand-in scene files read as the reader expects scenes (points, objects with ids)."""
    d = load_standin_scene(path)
    return {**d, "objects": [{"id": str(i)} for i in d["object_ids"]]}


def standin_midair(task, ctx) -> dict[str, np.ndarray]:
    _misbehave(ctx)
    p = task.params
    rng = ctx.rng
    n = p["synthesis"]["per_object"]
    j = JOINTS[p["gripper"]]
    pose = np.concatenate([rng.normal(0, 0.1, (n, 3)), rng.normal(size=(n, 4))], axis=1)
    pose[:, 3:] /= np.linalg.norm(pose[:, 3:], axis=1, keepdims=True)
    axis = rng.random((n, 6)) < 0.9
    return {
        "pose": pose,
        "joints": rng.uniform(0, 1, (n, j)),
        "axis_pass": axis,
        "passed": axis.all(axis=1),
    }


def standin_inscene(task, ctx) -> dict[str, np.ndarray]:
    _misbehave(ctx)
    p = task.params
    scene = load_standin_scene(ctx.scene_file())
    rng = ctx.rng
    cols: dict[str, list] = {k: [] for k in schema.INSCENE_FIELDS}
    for k, oid in enumerate(scene["object_ids"]):
        m = ctx.midair(p["gripper"], str(oid))
        keep = m["passed"] & (rng.random(len(m["passed"])) < 0.5)
        n = int(keep.sum())
        cols["object_index"].append(np.full(n, k))
        cols["palm_pos"].append(m["pose"][keep, :3] + scene["poses"][k, :3])
        cols["quat"].append(m["pose"][keep, 3:])
        cols["joints"].append(m["joints"][keep])
        cols["approach_angle"].append(rng.uniform(0.5, 1.5, n))
        cols["min_link_height"].append(rng.uniform(0.005, 0.1, n))
        cols["max_penetration"].append(rng.uniform(0, 0.01, n))
        cols["seeds"].append(rng.integers(0, CLOUD, (n, p["transfer"]["seeds_per_grasp"])))
    j = JOINTS[p["gripper"]]
    out = {}
    for k, v in cols.items():
        out[k] = np.concatenate(v) if v else np.zeros((0,))
    out["joints"] = out["joints"].reshape(-1, j)
    out["palm_pos"] = out["palm_pos"].reshape(-1, 3)
    out["quat"] = out["quat"].reshape(-1, 4)
    out["seeds"] = out["seeds"].reshape(-1, p["transfer"]["seeds_per_grasp"])
    return out


STANDINS = TaskFunctions(
    scene=f"{HERE}:standin_scene",
    midair=f"{HERE}:standin_midair",
    inscene=f"{HERE}:standin_inscene",
)


def standin_recipe(**kw) -> Recipe:
    """A tiny recipe on procedural objects whose tasks are the stand-ins above."""
    from seededgrasp.dataset.recipes import tiny

    base = dataclasses.replace(tiny(), tasks=STANDINS, train_scenes=3, eval_scenes=2)
    syn = kw.pop("per_object", 12)
    base = dataclasses.replace(base, synthesis=dataclasses.replace(base.synthesis, per_object=syn))
    return dataclasses.replace(base, **kw)


def all_arrays(root: Path) -> dict[str, np.ndarray]:
    """Every array of every shard and every scene file under ``root``, by relative path."""
    from seededgrasp.dataset.store import find_shards, read_shard

    out = {}
    for shard in find_shards(root):
        for name, a in read_shard(shard).items():
            out[f"{shard.relative_to(root)}/{name}"] = a
    for f in sorted((root / "scenes").rglob("*.npz")):
        for name, a in load_standin_scene(f).items():
            out[f"{f.relative_to(root)}/{name}"] = a
    return out
