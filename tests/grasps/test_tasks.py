"""The dataset runner's task functions on a real generated scene and real shards."""

from __future__ import annotations

import numpy as np
import pytest

from seededgrasp.dataset import schema
from seededgrasp.dataset.store import write_shard
from seededgrasp.dataset.tasks import Task, TaskContext, inscene_task, midair_task
from seededgrasp.grasps.config import SynthesisConfig, TransferConfig
from seededgrasp.grasps.synthesize import synthesize_object
from seededgrasp.grasps.transfer import check_grasp
from seededgrasp.scenes import load
from shared_helpers import procedural_scenes

FAST = SynthesisConfig(per_object=8, axis_test_duration=0.3)


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    return procedural_scenes(tmp_path_factory.mktemp("grasp_scenes"), 1, 5, 4)[0]


def test_midair_task_is_synthesize_object():
    params = {
        "gripper": "franka_panda",
        "object_set": "procedural",
        "object_id": "p07_purple_cube",
        "synthesis": {**FAST.__dict__, "per_object": 2},
    }
    task = Task("midair", "franka_panda/p07_purple_cube", "x.zarr", params)
    arrays, meta = midair_task(task, TaskContext(None, 11, task))
    direct = synthesize_object(
        "franka_panda",
        "procedural",
        "p07_purple_cube",
        2,
        11,
        SynthesisConfig(**params["synthesis"]),
    )
    for k in direct:
        np.testing.assert_array_equal(arrays[k], direct[k])
    assert meta["synthesized"] == 2 and meta["passed"] == int(direct["passed"].sum())


def test_inscene_task_rows_recheck_on_a_real_scene(tmp_path, scene_file):
    scene = load(scene_file)
    root = tmp_path / "ds"
    gripper = "franka_panda"
    for oid in sorted({o.id for o in scene.objects}):
        arrays = synthesize_object(gripper, "procedural", oid, FAST.per_object, 0, FAST)
        write_shard(
            root, schema.midair_path(gripper, oid), "midair", f"{gripper}/{oid}", arrays, {}
        )
    rel = "scenes/train/scene_00000.npz"
    (root / rel).parent.mkdir(parents=True)
    (root / rel).write_bytes(scene_file.read_bytes())
    cfg = TransferConfig()
    task = Task(
        "inscene",
        f"{gripper}/train/scene_00000",
        "y.zarr",
        {
            "gripper": gripper,
            "split": "train",
            "scene": "scene_00000",
            "scene_file": rel,
            "object_set": "procedural",
            "transfer": cfg.__dict__,
        },
    )
    out, meta = inscene_task(task, TaskContext(root, 0, task))
    n = len(out["object_index"])
    assert schema.validate_arrays("inscene", out, "test") == n
    assert 1 <= n <= meta["candidates"] and meta["kept"] == n
    specs = [scene.object_set().get(o.id) for o in scene.objects]
    poses = np.stack([o.pose for o in scene.objects])
    for r in range(n):
        c = check_grasp(
            gripper,
            out["palm_pos"][r],
            out["quat"][r],
            out["joints"][r],
            specs,
            poses,
            scene.table_plane,
            cfg,
        )
        assert c.ok, (r, c)
        assert (scene.labels[out["seeds"][r]] == out["object_index"][r]).all()
