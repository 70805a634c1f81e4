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
        grippers=("franka_panda", "allegro"),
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
        assert seed.seeder == f"oracle:eval#{i}" and f"{s['gripper']} grasp" in seed.explanation
    other = split.scene(split.sample(len(split) - 1)["scene"].split("/", 1)[1])
    first_scene = split.sample(0)["scene"]
    assert split.sample(len(split) - 1)["scene"] != first_scene  # two scenes with grasps
    with pytest.raises(SeededGraspError, match="belongs to scene .*scene_0000.\\.npz"):
        seeders.get("oracle:0", dataset=dataset).seed(other, "", rng=np.random.default_rng())


def test_oracle_spec_index_and_sample_option_agree(dataset):
    """``oracle:N`` is sample N (bug: an explicit sample=None hid it); a second index that
    differs is refused, the same one is fine."""
    split = open_dataset(dataset).split("eval")
    last = len(split) - 1
    by_spec = seeders.get(f"oracle:{last}", dataset=dataset, sample=None)
    by_option = seeders.get("oracle", dataset=dataset, sample=last)
    np.testing.assert_array_equal(by_spec.seed_indices, split.sample(last)["seeds"])
    np.testing.assert_array_equal(by_spec.seed_indices, by_option.seed_indices)
    same = seeders.get(f"oracle:{last}", dataset=dataset, sample=last)
    assert same.name == by_option.name == f"oracle:eval#{last}"
    with pytest.raises(SeededGraspError, match=f"oracle:{last} and sample=0 .*different grasps"):
        seeders.get(f"oracle:{last}", dataset=dataset, sample=0)
    for bad in ("-1", "1.5", "x"):
        with pytest.raises(SeededGraspError, match="whole number|comma-separated"):
            seeders.get(f"oracle:{bad}", dataset=dataset)


def test_oracle_sample_out_of_range_names_the_range(dataset):
    n = len(open_dataset(dataset).split("eval"))
    for i in (n, 99999999):
        with pytest.raises(
            SeededGraspError, match=rf"oracle sample.*has {n} grasps; give an index in 0\.\.{n - 1}"
        ):
            seeders.get("oracle", dataset=dataset, sample=i)
    with pytest.raises(SeededGraspError, match="has no grasps"):
        seeders.get("oracle", dataset=dataset, sample=0, split="train")  # 0 train scenes


def test_reader_index_error_is_a_one_line_user_error(dataset):
    split = open_dataset(dataset).split("eval")
    with pytest.raises(SeededGraspError, match=rf"grasp index {len(split)} is out of range"):
        split.sample(len(split))
    with pytest.raises(IndexError):  # still an IndexError for sequence code
        split.sample(-1)


def test_oracle_gripper_indexes_that_grippers_grasps(dataset):
    split = open_dataset(dataset).split("eval")
    counts = split.counts()
    assert list(counts) == ["franka_panda", "allegro"] and min(counts.values()) >= 2
    flat = {g: [i for i in range(len(split)) if split.sample(i)["gripper"] == g] for g in counts}
    for g, rows in flat.items():
        for k, i in enumerate(rows):
            oracle = seeders.get(f"oracle:{k}", dataset=dataset, gripper=g)
            np.testing.assert_array_equal(oracle.seed_indices, split.sample(i)["seeds"])
            assert oracle.name == f"oracle:eval/{g}#{k}" and oracle.source["gripper"] == g
        n = len(rows)
        with pytest.raises(
            SeededGraspError, match=rf"has {n} {g} grasps; give an index in 0\.\.{n - 1}"
        ):
            seeders.get(f"oracle:{n}", dataset=dataset, gripper=g)
    with pytest.raises(SeededGraspError, match="unknown gripper 'nope'.*franka_panda, allegro"):
        seeders.get("oracle:0", dataset=dataset, gripper="nope")
    with pytest.raises(SeededGraspError, match="unknown gripper 'robotiq_3finger'"):
        seeders.get("oracle:0", dataset=dataset, gripper="robotiq_3finger")  # none in the data
    with pytest.raises(SeededGraspError, match="drop the gripper"):
        seeders.get("oracle", seed_indices=[1, 2], gripper="allegro")


def _seed_run(dataset, scene: str, *flags: str) -> tuple[int, str, str]:
    import contextlib
    import io

    from seededgrasp import cli

    out, err = io.StringIO(), io.StringIO()
    argv = ["seed", "run", "--scene", str(dataset / f"scenes/{scene}.npz"), "--prompt", "it"]
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = cli.main([*argv, "--dataset", str(dataset), "--json", *flags])
        except SystemExit as exc:
            code = exc.code
    return code, out.getvalue(), err.getvalue()


def test_seed_run_oracle_flags(dataset):
    """``seed run``: oracle:N works, a conflicting --sample / an index past the split / an
    unknown --gripper are one-line errors (exit 2), and --gripper picks that gripper's grasp."""
    import json

    split = open_dataset(dataset).split("eval")
    i = len(split) - 1
    s = split.sample(i)
    code, out, _ = _seed_run(dataset, s["scene"], "--seeder", f"oracle:{i}")
    assert code == 0
    got = json.loads(out)
    assert got["seeder"] == f"oracle:eval#{i}" and got["index"] in s["seeds"].tolist()
    for flags, message in (
        (["--seeder", f"oracle:{i}", "--sample", "0"], "name different grasps"),
        (["--seeder", "oracle", "--sample", "99999999"], f"give an index in 0..{len(split) - 1}"),
        (["--seeder", "oracle:0", "--gripper", "nope"], "has grasps of franka_panda, allegro"),
    ):
        code, out, err = _seed_run(dataset, s["scene"], *flags)
        assert code == 2 and message in err and err.count("\n") == 1, err
        assert "Traceback" not in err and out == ""
    first_allegro = next(k for k in range(len(split)) if split.sample(k)["gripper"] == "allegro")
    a = split.sample(first_allegro)
    code, out, _ = _seed_run(
        dataset, a["scene"], "--seeder", "oracle", "--sample", "0", "--gripper", "allegro"
    )
    got = json.loads(out)
    assert code == 0 and got["seeder"] == "oracle:eval/allegro#0"
    assert got["index"] in a["seeds"].tolist() and "allegro grasp" in got["explanation"]
