"""The shipped scene task: one real scene (MuJoCo drop + renders) per task, deterministic."""

from __future__ import annotations

import dataclasses

from seededgrasp.dataset.recipes import tiny
from seededgrasp.dataset.split import object_ids
from seededgrasp.dataset.tasks import execute, plan


def test_scene_task_writes_a_loadable_scene_of_its_split_objects(tmp_path):
    from seededgrasp.scenes import load

    recipe = dataclasses.replace(tiny(), min_objects=2, max_objects=3)
    scenes = plan(recipe)[0]
    task = next(t for t in scenes if t.key == "eval/scene_00000")
    results = [
        execute(task, str(root), recipe.seed, recipe.tasks.scene, 64)
        for root in (tmp_path / "a", tmp_path / "b")
    ]
    assert all(r.ok for r in results), results[0].error
    a, b = (tmp_path / x / task.output for x in "ab")
    assert a.read_bytes() == b.read_bytes()  # same task, same file, whichever worker
    scene = load(a)
    ids = [o.id for o in scene.objects]
    assert 2 <= len(ids) <= 3 and set(ids) <= set(object_ids("procedural-eval"))
    assert scene.points.shape == (2048, 3)
