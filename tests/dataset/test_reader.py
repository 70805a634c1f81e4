"""The reader: index per split and gripper, samples, uniform sampling, corruption, pickling."""

from __future__ import annotations

import pickle
from collections import Counter

import numpy as np
import pytest
from dataset_helpers import scene_loader

from seededgrasp.dataset import open_dataset, schema
from seededgrasp.dataset.source import GraspSource
from seededgrasp.dataset.stats import dataset_stats
from seededgrasp.dataset.store import ShardError, read_shard
from seededgrasp.errors import SeededGraspError
from seededgrasp.geometry import quat_to_matrix
from seededgrasp.train.data import draw_sample


def test_index_matches_stats_and_samples_match_shards(built):
    ds = open_dataset(built, scene_loader=scene_loader)
    stats = dataset_stats(built)
    for split in ("train", "eval"):
        reader = ds.split(split)
        counts = reader.counts()
        assert len(reader) == sum(counts.values())
        for g, row in stats["grippers"].items():
            assert counts.get(g, 0) == row[f"in_scene_{split}"]
    reader = ds.split("train")
    seen = Counter()
    for i in range(len(reader)):
        s = reader.sample(i)
        seen[s["gripper"]] += 1
        scene = s["scene"].split("/")[1]
        shard = read_shard(built / schema.inscene_path(s["gripper"], "train", scene))
        rows = np.flatnonzero((shard["palm_pos"] == s["palm_pos"]).all(1))
        assert len(rows) == 1
        r = rows[0]
        np.testing.assert_array_equal(shard["joints"][r], s["joints"])
        np.testing.assert_array_equal(shard["seeds"][r], s["seeds"])
        np.testing.assert_allclose(s["rotation"], quat_to_matrix(shard["quat"][r]))
        assert s["points"].shape == (64, 3) and s["seeds"].shape == (8,)
    assert seen == Counter(reader.counts())
    with pytest.raises(IndexError):
        reader.sample(len(reader))


def test_one_grippers_reader_is_its_slice_of_the_split(built):
    """split(name, gripper) holds that gripper's grasps alone, in the whole split's order."""
    ds = open_dataset(built, scene_loader=scene_loader)
    full = ds.split("train")
    start = 0
    for g, n in full.counts().items():
        mine = ds.split("train", g)
        assert mine.grippers() == [g] and len(mine) == n
        for k in (0, n - 1):
            a, b = mine.sample(k), full.sample(start + k)
            assert a["gripper"] == g and a["scene"] == b["scene"]
            np.testing.assert_array_equal(a["palm_pos"], b["palm_pos"])
        with pytest.raises(IndexError, match=rf"has {n} {g} grasps; give an index in 0\.\.{n - 1}"):
            mine.sample(n)
        start += n
    with pytest.raises(SeededGraspError, match="unknown gripper 'nope'.*has grasps of"):
        ds.split("train", "nope")


def test_is_a_grasp_source_for_the_trainer(built):
    reader = open_dataset(built, scene_loader=scene_loader).split("train")
    assert isinstance(reader, GraspSource)
    assert reader.grippers() == ["allegro", "franka_panda", "robotiq_3finger"]
    g = reader.grippers()[0]
    scene = reader.scenes(g)[0]
    for obj in reader.objects(g, scene):
        block = reader.grasps(g, scene, obj)
        assert len(block) > 0 and block.joints.shape[1] == 16
        np.testing.assert_allclose(np.linalg.det(block.hand_rotations), 1.0, atol=1e-9)
    sample = draw_sample(reader, np.random.default_rng(0))
    assert sample.seed_index in sample.seed_indices


def test_uniform_index_is_uniform_over_grippers(built):
    reader = open_dataset(built, scene_loader=scene_loader).split("train")
    rng = np.random.default_rng(0)
    picks = Counter(reader.sample(reader.uniform_index(rng))["gripper"] for _ in range(3000))
    for g in reader.grippers():
        assert abs(picks[g] / 3000 - 1 / 3) < 0.04  # ~4 sigma


def test_uniform_index_is_uniform_over_objects_not_grasps(built):
    reader = open_dataset(built, scene_loader=scene_loader).split("train")
    rng = np.random.default_rng(1)
    shard = reader._by_scene[("allegro", "scene_00000")]
    sizes = {k: len(v) for k, v in shard.groups.items()}
    hits = Counter()
    for _ in range(6000):
        i = reader.uniform_index(rng)
        s = reader.sample(i)
        if s["gripper"] == "allegro" and s["scene"].endswith("scene_00000"):
            hits[s["object_index"]] += 1
    total = sum(hits.values())
    assert set(hits) == set(sizes) and total > 300
    for k in sizes:  # every object of the scene drawn about equally often
        assert abs(hits[k] / total - 1 / len(sizes)) < 0.1


def test_corrupt_shard_is_not_read_silently(built_copy):
    shard = built_copy / schema.inscene_path("franka_panda", "train", "scene_00000")
    f = next(p for p in (shard / "joints").rglob("*") if p.is_file() and p.name != "zarr.json")
    f.unlink()
    reader = open_dataset(built_copy, scene_loader=scene_loader).split("train")
    i = next(
        i
        for i in range(len(reader))
        if reader._shards[int(np.searchsorted(reader._starts, i, side="right") - 1)].path == shard
    )
    with pytest.raises(ShardError) as err:
        reader.sample(i)
    assert err.value.path == shard
    # a shard whose index array is damaged fails at open, or is skipped with a warning
    g = next(
        p for p in (shard / "object_index").rglob("*") if p.is_file() and p.name != "zarr.json"
    )
    g.write_bytes(g.read_bytes()[:-4])
    with pytest.raises(ShardError):
        open_dataset(built_copy, scene_loader=scene_loader).split("train")
    with pytest.warns(UserWarning, match="corrupt shard"):
        skipping = open_dataset(built_copy, scene_loader=scene_loader, on_corrupt="skip")
        reader = skipping.split("train")
    assert [e.path for e in reader.corrupt] == [shard]
    assert "scene_00000" not in reader.scenes("franka_panda")


def test_pickles_without_its_caches(built):
    reader = open_dataset(built, scene_loader=scene_loader).split("eval")
    first = reader.sample(0)
    clone = pickle.loads(pickle.dumps(reader))
    assert len(clone._arrays) == 0 and len(clone) == len(reader)
    np.testing.assert_array_equal(clone.sample(0)["joints"], first["joints"])


def test_not_a_dataset_is_refused(tmp_path):
    with pytest.raises(SeededGraspError, match="not a dataset folder"):
        open_dataset(tmp_path)
