"""The oracle seeder reading a ground-truth seed from a (small, real-scene) dataset."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import seededgrasp.seeders as seeders
from seededgrasp.dataset import open_dataset
from seededgrasp.dataset.recipes import TaskFunctions, tiny
from seededgrasp.dataset.runner import build
from seededgrasp.errors import SeededGraspError

TASKS = "seeder_dataset_tasks"


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    recipe = dataclasses.replace(
        tiny(),
        grippers=("franka_panda",),
        train_scenes=0,
        eval_scenes=2,
        min_objects=2,
        max_objects=3,
        tasks=TaskFunctions(
            scene="seededgrasp.dataset.tasks:scene_task",
            midair=f"{TASKS}:midair",
            inscene=f"{TASKS}:inscene",
        ),
    )
    root = tmp_path_factory.mktemp("oracle") / "ds"
    assert build(recipe, root, backend="inline", progress=False).complete
    return root


def test_oracle_from_dataset_sample(dataset):
    split = open_dataset(dataset).split("eval")
    assert len(split) >= 2
    for i in range(len(split)):
        s = split.sample(i)
        scene = split.scene(s["scene"].split("/", 1)[1])
        oracle = seeders.get(f"oracle:{i}", dataset=dataset)
        seed = oracle.seed(scene, "", rng=np.random.default_rng(i))
        assert seed.index in set(s["seeds"].tolist())
        assert seed.label == s["object_index"] and seed.object == s["object_id"]
        assert seed.seeder == f"oracle:eval#{i}" and "franka_panda grasp" in seed.explanation
    other = split.scene(split.sample(len(split) - 1)["scene"].split("/", 1)[1])
    first_scene = split.sample(0)["scene"]
    assert split.sample(len(split) - 1)["scene"] != first_scene  # two scenes with grasps
    with pytest.raises(SeededGraspError, match="belongs to scene"):
        seeders.get("oracle:0", dataset=dataset).seed(other, "", rng=np.random.default_rng())
