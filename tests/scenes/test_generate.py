"""Scene generation: stored arrays, recorded objects, determinism, resuming, failures, bad input."""

from __future__ import annotations

import numpy as np
import pytest
import tyro

from seededgrasp.errors import SeededGraspError
from seededgrasp.labels import TABLE
from seededgrasp.objects import load_set
from seededgrasp.scenes import list_dir, load
from seededgrasp.scenes.cli import COMMANDS
from seededgrasp.scenes.drop import DropConfig
from seededgrasp.scenes.format import ARRAYS
from seededgrasp.scenes.generate import GenerateConfig, generate


def test_every_stored_array_has_its_shape_and_dtype(proc_dir, ycb_dir):
    files = list_dir(proc_dir) + list_dir(ycb_dir)
    assert [p.name for p in list_dir(proc_dir)] == ["scene_00000.npz", "scene_00001.npz"]
    for path in files:
        scene = load(path)
        k = len(scene.objects)
        want = {
            "points": (2048, 3),
            "normals": (2048, 3),
            "curvature": (2048,),
            "labels": (2048,),
            "point_view": (2048,),
            "bev_rgb": (512, 512, 3),
            "bev_depth": (512, 512),
            "bev_labels": (512, 512),
            "view_rgb": (4, 240, 320, 3),
            "cam_K": (5, 3, 3),
            "cam_T": (5, 4, 4),
            "object_poses": (k, 4, 4),
        }
        with np.load(path) as npz:
            for name, (dtype, _) in ARRAYS.items():
                assert npz[name].dtype == np.dtype(dtype), name
                assert npz[name].shape == want[name], name
        np.testing.assert_allclose(np.linalg.norm(scene.normals, axis=1), 1.0, atol=1e-4)
        assert ((scene.curvature >= 0) & (scene.curvature <= 1 / 3 + 1e-6)).all()
        assert set(np.unique(scene.labels)) <= set(range(-1, k))


def test_objects_recorded_and_on_the_table(proc_dir, ycb_dir, ycb_ids):
    for path, ids in ((list_dir(proc_dir)[0], None), (list_dir(ycb_dir)[0], ycb_ids)):
        scene = load(path)
        objects = scene.object_set()
        assert 4 <= len(scene.objects) <= 8 if ids is None else len(scene.objects) == 3
        for o in scene.objects:
            entry = objects.entry(o.id)
            assert (o.name, o.description) == (entry["name"], entry["description"])
            assert np.allclose(o.rgb, entry["rgb"])
            np.testing.assert_allclose(o.pose[:3, 3], o.pos)
            assert np.linalg.norm(o.quat) == pytest.approx(1.0)
            assert np.abs(o.pos[:2]).max() < 0.4 and -0.05 < o.pos[2] < 0.4
            if ids is not None:
                assert o.id in ids
        np.testing.assert_array_equal(scene.table_plane, [0, 0, 1, 0])
        assert scene.meta["seed"] in (7, 3)


def test_cloud_is_biased_away_from_the_table(proc_dir):
    scene = load(list_dir(proc_dir)[0])
    table = scene.labels == TABLE
    assert table.sum() == round(0.15 * 2048)  # the default bias strength
    assert np.abs(scene.points[table, 2]).max() < 3e-3  # table points lie on the plane
    assert scene.points[~table, 2].min() > -3e-3


def test_same_seed_same_bytes_and_resume_makes_only_missing(proc_dir, tmp_path, scene_cfg):
    out = tmp_path / "resumed"
    generate(GenerateConfig(out=out, count=1, seed=7, scene=scene_cfg()), progress=False)
    first = out / "scene_00000.npz"
    stamp = first.stat().st_mtime_ns
    summary = generate(GenerateConfig(out=out, count=2, seed=7, scene=scene_cfg()), progress=False)
    assert summary["existing"] == 1 and summary["written"] == 1
    assert first.stat().st_mtime_ns == stamp  # not rewritten
    for name in ("scene_00000.npz", "scene_00001.npz"):
        assert (out / name).read_bytes() == (proc_dir / name).read_bytes()
    assert (out / "config.json").is_file()


def test_other_seed_other_scene_and_resume_with_other_settings_refused(
    proc_dir, tmp_path, scene_cfg
):
    out = tmp_path / "other"
    generate(GenerateConfig(out=out, count=1, seed=8, scene=scene_cfg()), progress=False)
    a, b = load(out / "scene_00000.npz"), load(proc_dir / "scene_00000.npz")
    assert a.points.shape == b.points.shape and not np.array_equal(a.points, b.points)
    with pytest.raises(SeededGraspError, match="other settings"):
        generate(GenerateConfig(out=out, count=2, seed=9, scene=scene_cfg()), progress=False)


def test_scene_that_never_settles_is_dropped_and_counted(tmp_path, scene_cfg):
    cfg = GenerateConfig(
        out=tmp_path, count=1, seed=0, scene=scene_cfg(settle_time=0.02, max_attempts=2)
    )
    summary = generate(cfg, progress=False)
    assert summary["written"] == 0 and list(summary["dropped"]) == ["0"]
    assert all("did not come to rest" in r for r in summary["dropped"]["0"])
    assert list_dir(tmp_path) == []


def test_bad_input_refused(tmp_path):
    with pytest.raises(SeededGraspError, match="count"):
        GenerateConfig(out=tmp_path, count=0)
    with pytest.raises(SeededGraspError, match="max_objects"):
        DropConfig(max_objects=11)
    with pytest.raises(SeededGraspError, match="min_objects"):
        DropConfig(min_objects=0)
    with pytest.raises(SeededGraspError, match="unknown object set"):
        generate(GenerateConfig(out=tmp_path, count=1, objects="no-such-set"), progress=False)
    with pytest.raises(SeededGraspError, match="count"):
        tyro.extras.subcommand_cli_from_dict(
            COMMANDS, args=["generate", "--out", str(tmp_path), "--count", "0"]
        )
    with pytest.raises(SeededGraspError, match="max_objects"):
        tyro.extras.subcommand_cli_from_dict(
            COMMANDS, args=["generate", "--out", str(tmp_path), "--scene.drop.max-objects", "11"]
        )
    assert not (tmp_path / "scene_00000.npz").exists()


def test_procedural_set_has_the_recorded_ids(proc_dir):
    ids = set(load_set("procedural").ids)
    for path in list_dir(proc_dir):
        assert {o.id for o in load(path).objects} <= ids
