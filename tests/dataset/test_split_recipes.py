"""Recipes and the train/eval split: validated settings, no eval object in a train scene."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from dataset_helpers import load_standin_scene

from seededgrasp.dataset import schema
from seededgrasp.dataset.recipes import Recipe, get_recipe
from seededgrasp.dataset.split import make_split, object_ids
from seededgrasp.errors import SeededGraspError
from seededgrasp.grasps.config import SynthesisConfig, TransferConfig
from seededgrasp.objects import eval_ids, load_set


def test_built_train_scenes_hold_no_eval_object(built):
    desc = json.loads((built / schema.DATASET_FILE).read_text())
    train_ids = set(desc["splits"]["train"]["object_ids"])
    eval_set = set(desc["splits"]["eval"]["object_ids"])
    assert train_ids and eval_set and not train_ids & eval_set
    seen = {"train": set(), "eval": set()}
    for split in seen:
        files = sorted((built / "scenes" / split).glob("*.npz"))
        assert len(files) == desc["splits"][split]["scenes"]
        for f in files:
            seen[split] |= {str(i) for i in load_standin_scene(f)["object_ids"]}
    assert seen["train"] <= train_ids and not seen["train"] & eval_set
    assert seen["eval"] <= eval_set
    # the in-scene tasks of each split read only that split's objects' mid-air grasps
    plan = json.loads((built / schema.PLAN_FILE).read_text())["tasks"]
    assert sum(t["kind"] == "inscene" for t in plan) == 3 * (3 + 2)


def test_procedural_partition_is_fixed_and_disjoint():
    train, held = object_ids("procedural-train"), object_ids("procedural-eval")
    assert set(train) | set(held) == set(load_set("procedural").ids)
    assert not set(train) & set(held) and len(held) == 3
    assert object_ids("procedural-eval") == held  # same on every call


def test_ycb_split_is_disjoint():
    train, held = object_ids("ycb-train"), object_ids("ycb-eval")
    assert set(held) == set(eval_ids()) and len(train) >= 40
    assert not set(train) & set(held)
    make_split("ycb-train", "ycb-eval", 2, 1)


def test_overlapping_sets_are_refused():
    with pytest.raises(SeededGraspError, match="share"):
        make_split("procedural", "procedural-eval", 2, 1)
    with pytest.raises(SeededGraspError, match="unknown object set"):
        make_split("no-such-set", "procedural-eval", 2, 1)


def test_named_recipes_state_their_scale():
    tiny, default, paper = (get_recipe(n) for n in ("tiny", "default", "paper"))
    assert tiny.train_objects == "procedural-train" and tiny.train_scenes + tiny.eval_scenes <= 10
    assert default.train_scenes >= 200 and default.eval_scenes >= 50
    assert (default.train_objects, default.eval_objects) == ("ycb-train", "ycb-eval")
    assert (paper.train_scenes, paper.eval_scenes) == (504, 106)
    for r in (tiny, default, paper):
        assert r.grippers == ("franka_panda", "robotiq_3finger", "allegro")
        assert r.transfer == TransferConfig()
        assert (
            r.transfer.approach_min_angle,
            r.transfer.table_clearance,
            r.transfer.max_penetration,
            r.transfer.seeds_per_grasp,
        ) == (0.5, 0.005, 0.010, 8)


def test_overrides_and_round_trip():
    r = get_recipe("tiny", seed=5, per_object=3, grippers=["allegro"], train_scenes=None)
    assert (r.seed, r.synthesis.per_object, r.grippers, r.train_scenes) == (5, 3, ("allegro",), 4)
    assert Recipe.from_dict(json.loads(json.dumps(r.to_dict()))) == r
    with pytest.raises(SeededGraspError, match="unknown recipe 'huge'"):
        get_recipe("huge")
    with pytest.raises(SeededGraspError, match="unknown recipe fields"):
        get_recipe("tiny", colour="red")


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: Recipe(grippers=()), "at least one gripper"),
        (lambda: Recipe(grippers=("allegro", "allegro")), "twice"),
        (lambda: Recipe(grippers=("panda",)), "unknown gripper 'panda'; valid names: allegro"),
        (lambda: Recipe(min_objects=0), "1 <= min <= max <= 10"),
        (lambda: Recipe(max_objects=11), "1 <= min <= max <= 10"),
        (lambda: Recipe(train_scenes=0, eval_scenes=0), "at least one scene"),
        (lambda: Recipe(train_scenes=-1), ">= 0"),
        (lambda: SynthesisConfig(per_object=0), "per_object"),
        (lambda: SynthesisConfig(axis_tolerance=0), "axis_tolerance"),
        (lambda: TransferConfig(approach_min_angle=2.0), "approach_min_angle"),
        (lambda: TransferConfig(max_penetration=-1), "max_penetration"),
        (lambda: dataclasses.replace(Recipe().tasks, midair="nocolon"), "package.module:function"),
    ],
)
def test_bad_settings_are_refused(make, message):
    with pytest.raises(SeededGraspError, match=message.replace("(", r"\(")):
        make()


def test_task_rng_depends_on_seed_kind_and_key():
    from seededgrasp.dataset.tasks import Task, TaskContext

    t = Task("midair", "allegro/a", "x")
    a = TaskContext(None, 0, t).rng.random(4)
    assert np.array_equal(a, TaskContext(None, 0, t).rng.random(4))
    assert not np.array_equal(a, TaskContext(None, 1, t).rng.random(4))
    assert not np.array_equal(
        a, TaskContext(None, 0, Task("midair", "allegro/b", "x")).rng.random(4)
    )


def test_a_recipe_stored_with_the_old_task_names_is_the_same_recipe():
    """Datasets and pins written before the adapters moved to dataset/ still match."""
    from seededgrasp.dataset.recipes import stored_recipe
    from seededgrasp.dataset.tasks import inscene_task, midair_task, resolve

    new = get_recipe("default").to_dict()
    old = json.loads(json.dumps(new))
    old["tasks"]["midair"] = "seededgrasp.grasps.synthesize:midair_task"
    old["tasks"]["inscene"] = "seededgrasp.grasps.transfer:inscene_task"
    assert old != new and stored_recipe(old) == new
    back = Recipe.from_dict(old)
    assert back.to_dict() == new
    assert resolve(back.tasks.midair) is midair_task
    assert resolve(back.tasks.inscene) is inscene_task
    other = json.loads(json.dumps(new))
    other["tasks"]["midair"] = "mypkg.tasks:midair"
    assert stored_recipe(other) != new  # a user's own task function stays different


def test_a_folder_object_set_is_recorded_as_the_folder_it_resolves_to(tmp_path, monkeypatch):
    """Scenes and dataset.json name the object set; a relative folder would name another
    folder (or none) from another working directory, so it is recorded resolved."""
    (tmp_path / "mine").mkdir()
    monkeypatch.chdir(tmp_path)
    r = get_recipe("tiny", train_objects="mine", eval_objects="ycb-eval")
    assert r.train_objects == str((tmp_path / "mine").resolve()) and r.eval_objects == "ycb-eval"
    assert dataclasses.replace(r, seed=3).train_objects == r.train_objects


def test_build_refuses_a_gripper_typo_before_writing(tmp_path, capsys):
    from seededgrasp.cli import main

    with pytest.raises(SystemExit) as code:
        main(["dataset", "build", "--out", str(tmp_path / "d"), "--recipe", "tiny",
              "--grippers", "panda"])  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert code.value.code == 2 and err == [
        "error: unknown gripper 'panda'; valid names: allegro, franka_panda, robotiq_3finger"
    ]
    assert not (tmp_path / "d").exists()
