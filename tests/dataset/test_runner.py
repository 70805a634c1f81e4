"""The build runner: resume after a killed worker, failing tasks, stats, recipe checks."""

from __future__ import annotations

import dataclasses
import io
import json
import shutil
from contextlib import redirect_stdout

import numpy as np
import pytest
import tyro
from dataset_helpers import all_arrays, standin_recipe

from seededgrasp.dataset import schema
from seededgrasp.dataset.cli import COMMANDS
from seededgrasp.dataset.recipes import TaskFunctions
from seededgrasp.dataset.runner import build
from seededgrasp.dataset.stats import dataset_stats, format_table
from seededgrasp.dataset.store import find_shards, verify_shard, write_shard
from seededgrasp.errors import SeededGraspError


def assert_same_dataset(a, b):
    x, y = all_arrays(a), all_arrays(b)
    assert sorted(x) == sorted(y)
    assert len(x) > 100
    for k in x:
        np.testing.assert_array_equal(x[k], y[k], err_msg=k)


def test_resume_after_killed_worker_matches_uninterrupted_build(built, tmp_path):
    root = tmp_path / "ds"
    root.mkdir()
    (root / "KILL").write_text("robotiq_3finger/p05_white_mug\n")
    recipe = standin_recipe()
    first = build(recipe, root, workers=2, backend="local", progress=False)
    assert not first.complete and first.interrupted
    assert ("midair", "robotiq_3finger/p05_white_mug") in first.interrupted
    assert first.done > 0  # work finished before the kill is kept
    for shard in find_shards(root):  # nothing half-written under a final name
        verify_shard(shard)
    mid = dataset_stats(root)
    assert mid["unfinished"] and not mid["corrupt"]
    (root / "KILL").unlink()
    second = build(recipe, root, workers=2, backend="local", progress=False)
    assert second.complete, second.summary()
    assert second.skipped == first.done  # only the unfinished tasks were redone
    assert_same_dataset(root, built)
    assert dataset_stats(root)["unfinished"] == []


def test_a_task_whose_pool_broke_after_its_shard_was_written_counts_as_done(built_copy):
    """A worker can finish its shard and the pool break before its result comes back
    (another worker died): the report must say what is on disk, not what came back."""
    from seededgrasp.dataset.runner import BuildReport, _record, prepare

    stages = prepare(standin_recipe(), built_copy)
    task = next(t for s in stages for t in s if t.kind == "midair")
    report = BuildReport()
    _record(built_copy, task, None, report)
    assert (report.done, report.interrupted) == (1, [])
    shutil.rmtree(built_copy / task.output)
    _record(built_copy, task, None, report)
    assert (report.done, report.interrupted) == (1, [(task.kind, task.key)])


def test_failing_task_is_reported_others_continue_rerun_retries(built, tmp_path):
    root = tmp_path / "ds"
    root.mkdir()
    (root / "FAIL").write_text("allegro/p02_blue_can\n")
    recipe = standin_recipe()
    first = build(recipe, root, backend="inline", progress=False)
    assert [(k, key) for k, key, _ in first.failed] == [("midair", "allegro/p02_blue_can")]
    assert "stand-in failure for allegro/p02_blue_can" in first.failed[0][2]
    # the other grippers finished; allegro's in-scene tasks of that split wait for the input
    blocked = {key.split("/")[0] for _, key in first.blocked}
    assert blocked == {"allegro"}
    s = dataset_stats(root)
    assert s["failed"][0]["key"] == "allegro/p02_blue_can"
    assert schema.midair_path("allegro", "p02_blue_can") in s["unfinished"]
    assert s["grippers"]["franka_panda"] == dataset_stats(built)["grippers"]["franka_panda"]
    assert "FAILED midair allegro/p02_blue_can" in format_table(s)
    (root / "FAIL").unlink()
    second = build(recipe, root, backend="inline", progress=False)
    assert second.complete, second.summary()
    assert not (root / schema.ERRORS_DIR / "midair" / "allegro__p02_blue_can.json").exists()
    assert dataset_stats(root)["failed"] == []
    assert_same_dataset(root, built)


def test_rerun_remakes_a_shard_without_metadata(built_copy):
    shard = built_copy / schema.midair_path("franka_panda", "p01_red_box")
    (shard / "zarr.json").unlink()
    s = dataset_stats(built_copy)
    assert [c["path"] for c in s["corrupt"]] == [str(shard)]
    report = build(standin_recipe(), built_copy, backend="inline", progress=False)
    assert report.complete and report.redone_corrupt == [
        schema.midair_path("franka_panda", "p01_red_box")
    ]
    assert report.done == 1
    verify_shard(shard)


def test_corrupt_shard_is_reported_by_stats_and_verify(built_copy):
    shard = built_copy / schema.inscene_path("allegro", "train", "scene_00001")
    f = next(p for p in (shard / "palm_pos").rglob("*") if p.is_file() and p.name != "zarr.json")
    f.write_bytes(f.read_bytes()[:-10])
    s = dataset_stats(built_copy)
    assert s["corrupt"] == [{"path": str(shard), "reason": s["corrupt"][0]["reason"]}]
    assert "palm_pos" in s["corrupt"][0]["reason"]
    assert f"CORRUPT {shard}" in format_table(
        s
    ) and "rerun `seededgrasp dataset build`" in format_table(s)
    out = io.StringIO()
    with redirect_stdout(out), pytest.raises(SystemExit) as exit_:
        tyro.extras.subcommand_cli_from_dict(COMMANDS, args=["verify", str(built_copy)])
    assert exit_.value.code == 1 and f"CORRUPT {shard}" in out.getvalue()
    assert "delete them and rerun" in out.getvalue()
    # the quick pass (metadata only) does not read the arrays
    assert dataset_stats(built_copy, verify=False)["corrupt"] == []


def _write(root, kind, rel, key, rows, passed=0, j=2, split="train"):
    rng = np.random.default_rng(rows)
    if kind == "midair":
        axis = np.zeros((rows, 6), bool)
        axis[:passed] = True
        arrays = {
            "pose": rng.random((rows, 7)),
            "joints": rng.random((rows, j)),
            "axis_pass": axis,
            "passed": axis.all(1),
        }
        params = {"gripper": key.split("/")[0]}
    else:
        arrays = {
            "object_index": np.zeros(rows, np.int16),
            "palm_pos": rng.random((rows, 3)),
            "quat": rng.random((rows, 4)),
            "joints": rng.random((rows, j)),
            "approach_angle": np.ones(rows, np.float32),
            "min_link_height": np.ones(rows, np.float32),
            "max_penetration": np.zeros(rows, np.float32),
            "seeds": np.zeros((rows, 8), np.int32),
        }
        params = {"gripper": key.split("/")[0], "split": split}
    write_shard(root, rel, kind, key, arrays, {"params": params})


def test_stats_counts_a_hand_made_store(tmp_path):
    m, i = schema.midair_path, schema.inscene_path
    _write(tmp_path, "midair", m("franka_panda", "a"), "franka_panda/a", 5, passed=3)
    _write(tmp_path, "midair", m("franka_panda", "b"), "franka_panda/b", 7, passed=4)
    _write(tmp_path, "midair", m("allegro", "a"), "allegro/a", 9, passed=0, j=16)
    _write(tmp_path, "inscene", i("franka_panda", "train", "s0"), "franka_panda/train/s0", 6)
    _write(tmp_path, "inscene", i("franka_panda", "train", "s1"), "franka_panda/train/s1", 0)
    _write(
        tmp_path,
        "inscene",
        i("franka_panda", "eval", "s0"),
        "franka_panda/eval/s0",
        2,
        split="eval",
    )
    _write(tmp_path, "inscene", i("allegro", "train", "s0"), "allegro/train/s0", 11, j=16)
    _write(
        tmp_path, "inscene", i("allegro", "eval", "s9"), "allegro/eval/s9", 4, j=16, split="eval"
    )
    (tmp_path / "scenes" / "train").mkdir(parents=True)
    for k in range(3):
        np.savez(tmp_path / "scenes" / "train" / f"scene_{k:05d}.npz", points=np.zeros((4, 3)))
    out = io.StringIO()
    with redirect_stdout(out):
        tyro.extras.subcommand_cli_from_dict(COMMANDS, args=["stats", str(tmp_path), "--json"])
    s = json.loads(out.getvalue())
    assert s["grippers"] == {
        "franka_panda": {"synthesized": 12, "filtered": 7, "in_scene_train": 6, "in_scene_eval": 2},
        "allegro": {"synthesized": 9, "filtered": 0, "in_scene_train": 11, "in_scene_eval": 4},
    }
    assert s["totals"] == {
        "synthesized": 21,
        "filtered": 7,
        "in_scene_train": 17,
        "in_scene_eval": 6,
    }
    assert s["scenes"] == {"train": 3, "eval": 0}
    assert s["corrupt"] == [] and s["failed"] == []


def test_stats_of_built_dataset_matches_its_arrays(built):
    s = dataset_stats(built)
    recipe = standin_recipe()
    desc = json.loads((built / schema.DATASET_FILE).read_text())
    n_objects = len(desc["splits"]["train"]["object_ids"]) + len(
        desc["splits"]["eval"]["object_ids"]
    )
    arrays = all_arrays(built)
    for g in recipe.grippers:
        row = s["grippers"][g]
        assert row["synthesized"] == n_objects * recipe.synthesis.per_object
        assert s["candidates_per_object"][g] == recipe.synthesis_for(g).per_object
        passed = sum(
            int(v.sum())
            for k, v in arrays.items()
            if k.startswith(f"midair/{g}/") and k.endswith("/passed")
        )
        assert row["filtered"] == passed
        for split in ("train", "eval"):
            rows = sum(
                len(v)
                for k, v in arrays.items()
                if k.startswith(f"inscene/{g}/{split}/") and k.endswith("/joints")
            )
            assert row[f"in_scene_{split}"] == rows
    assert s["scenes"] == {"train": recipe.train_scenes, "eval": recipe.eval_scenes}
    assert s["unfinished"] == [] and s["corrupt"] == []


def test_rebuilding_with_another_recipe_is_refused(built_copy):
    other = dataclasses.replace(standin_recipe(), seed=7)
    with pytest.raises(SeededGraspError, match=r"another recipe \(fields \['seed'\]"):
        build(other, built_copy, backend="inline", progress=False)


def test_resuming_with_another_mujoco_is_refused(built_copy):
    import mujoco

    meta = built_copy / "dataset.json"
    desc = json.loads(meta.read_text())
    assert desc["mujoco"] == mujoco.__version__  # recorded at the build's start
    build(standin_recipe(), built_copy, backend="inline", progress=False)  # same: resumes
    meta.write_text(json.dumps({**desc, "mujoco": "0.0.1"}))
    with pytest.raises(SeededGraspError, match=r"simulated with MuJoCo 0\.0\.1") as err:
        build(standin_recipe(), built_copy, backend="inline", progress=False)
    assert "install mujoco==0.0.1" in str(err.value) and "\n" not in str(err.value)
    del desc["mujoco"]  # a dataset from before the field: nothing to compare, it resumes
    meta.write_text(json.dumps(desc))
    build(standin_recipe(), built_copy, backend="inline", progress=False)


def test_missing_task_function_fails_early_with_a_clear_message(tmp_path):
    recipe = dataclasses.replace(
        standin_recipe(),
        tasks=TaskFunctions(
            scene="dataset_helpers:standin_scene",
            midair="no_such_module:f",
            inscene="dataset_helpers:standin_inscene",
        ),
    )
    with pytest.raises(SeededGraspError, match="task function no_such_module:f is not available"):
        build(recipe, tmp_path / "x", backend="inline", progress=False)
    recipe = dataclasses.replace(
        recipe, tasks=dataclasses.replace(recipe.tasks, midair="dataset_helpers:nothing_here")
    )
    with pytest.raises(SeededGraspError, match="has no function 'nothing_here'"):
        build(recipe, tmp_path / "x", backend="inline", progress=False)


def test_same_task_gives_same_shard_in_any_order(built, tmp_path):
    # tasks draw only from rng_for(seed, kind, key): building a second copy with the stages'
    # tasks in another order (different process, one worker) changes nothing
    root = tmp_path / "ds"
    report = build(standin_recipe(), root, workers=1, backend="local", progress=False)
    assert report.complete
    assert_same_dataset(root, built)
    shutil.rmtree(root)


def test_ray_backend_without_ray_says_how_to_install(monkeypatch, tmp_path):
    import sys

    monkeypatch.setitem(sys.modules, "ray", None)
    with pytest.raises(SeededGraspError, match=r"pip install 'seededgrasp\[ray\]'"):
        build(standin_recipe(), tmp_path / "x", backend="ray", progress=False)


def test_unknown_backend_is_refused(tmp_path):
    with pytest.raises(SeededGraspError, match="unknown backend 'slurm'"):
        build(standin_recipe(), tmp_path / "x", backend="slurm", progress=False)
