"""Scene generation: stored arrays, recorded objects, determinism, resuming, failures, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import tyro

from seededgrasp.assets import root
from seededgrasp.errors import SeededGraspError
from seededgrasp.labels import TABLE
from seededgrasp.objects import load_set
from seededgrasp.scenes import list_dir, load
from seededgrasp.scenes.cli import COMMANDS
from seededgrasp.scenes.drop import Drop, DropConfig
from seededgrasp.scenes.format import ARRAYS
from seededgrasp.scenes.generate import GenerateConfig, generate, summary_line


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
        out=tmp_path, count=1, seed=0, scene=scene_cfg(settle_time=0.02, max_attempts=3)
    )
    summary = generate(cfg, progress=False)
    assert summary["written"] == 0 and list(summary["dropped"]) == ["0"]
    assert all("did not come to rest" in r for r in summary["dropped"]["0"])
    assert list_dir(tmp_path) == []
    # the dropped scene's failed drops are counted (they were left out: "0 drop(s) resampled")
    assert summary["resampled_attempts"] == 3 == len(summary["dropped"]["0"])
    assert summary["failed_drop_reasons"] == {"did not come to rest within 0.02 s": 3}
    assert json.loads((tmp_path / "summary.json").read_text())["resampled_attempts"] == 3
    line = summary_line(summary, tmp_path)
    assert line.startswith("0 scene(s) written, 0 already there; 3 failed drop(s) ")
    assert "(3 x did not come to rest within 0.02 s): 1 scene(s) dropped after 3 of them" in line
    assert "resampled" not in line


def test_objects_off_the_table_are_counted_by_kind_and_recorded_by_name(tmp_path, scene_cfg):
    """A drop whose objects end outside the table's margin: the summary counts the kind
    (no object named), the dropped scene's record names the object of each attempt."""
    cfg = GenerateConfig(
        out=tmp_path,
        count=1,
        scene=scene_cfg(settle_time=0.02, max_attempts=2, table_margin=0.395),
    )
    summary = generate(cfg, progress=False)
    assert summary["failed_drop_reasons"] == {"an object ended off the table": 2}
    reasons = summary["dropped"]["0"]
    assert [r.split(": ")[0] for r in reasons] == ["attempt 0", "attempt 1"]
    assert all(r.split(": ", 1)[1].startswith("object ") for r in reasons)
    assert all(r.endswith(" ended off the table") and "an object" not in r for r in reasons)


def test_summary_line_tells_resampled_from_dropped():
    drop = Drop(["a"], np.zeros((1, 3)), np.zeros((1, 4))).fail("did not come to rest")
    assert drop.kind == drop.reason == "did not come to rest" and not drop.ok
    fails = [f"attempt {a}: object 025_mug ended off the table" for a in range(8)]
    summary = {
        "written": 4,
        "existing": 2,
        "resampled_attempts": 11,
        "failed_drop_reasons": {"an object ended off the table": 10, "did not come to rest": 1},
        "dropped": {"3": fails},
    }
    assert summary_line(summary, Path("o")) == (
        "4 scene(s) written, 2 already there; 11 failed drop(s) (10 x an object ended off the "
        "table, 1 x did not come to rest): 3 resampled into written scenes, 1 scene(s) dropped "
        "after 8 of them (reasons in o/summary.json) -> o"
    )
    quiet = {**summary, "resampled_attempts": 0, "failed_drop_reasons": {}, "dropped": {}}
    assert summary_line(quiet, Path("o")) == "4 scene(s) written, 2 already there -> o"


def _objects_folder(folder: Path, ids=("061_foam_brick", "005_tomato_soup_can")) -> Path:
    """A user objects folder: its own catalog.json, links to YCB meshes."""
    ycb = root() / "objects" / "ycb"
    catalog = json.loads((ycb / "catalog.json").read_text())
    folder.mkdir(parents=True)
    (folder / "catalog.json").write_text(json.dumps({k: catalog[k] for k in ids}))
    for oid in ids:
        (folder / oid).symlink_to(ycb / oid)
    return folder


def test_objects_dir_resumes_by_the_folder_not_as_typed(tmp_path, monkeypatch, scene_cfg):
    here, there = tmp_path / "here", tmp_path / "there"
    _objects_folder(here / "objs")
    _objects_folder(there / "objs")  # the same name and catalog, another folder
    out = tmp_path / "scenes"
    small = scene_cfg(min_objects=1, max_objects=2)

    def run(objects_dir, count=1):
        return generate(
            GenerateConfig(out=out, count=count, objects_dir=objects_dir, seed=1, scene=small),
            progress=False,
        )

    monkeypatch.chdir(here)
    run(Path("objs"))
    saved = json.loads((out / "config.json").read_text())["config"]
    assert saved["objects_dir"] == str((here / "objs").resolve())
    assert len(saved["objects_sha256"]) == 64
    # the same folder by its absolute path (or from elsewhere) resumes
    monkeypatch.chdir(there)
    assert run(here / "objs")["existing"] == 1
    config = (out / "config.json").read_bytes()

    def refused(objects_dir, match):
        with pytest.raises(SeededGraspError, match=match) as err:
            run(objects_dir, count=2)
        assert "\n" not in str(err.value) and "use a new --out folder" in str(err.value)
        assert [p.name for p in list_dir(out)] == ["scene_00000.npz"]  # nothing added
        assert (out / "config.json").read_bytes() == config

    # the same name typed in another working directory is another folder: refused
    refused(Path("objs"), "objects_dir differ")
    # the same folder with an edited catalog: refused
    catalog = json.loads((here / "objs" / "catalog.json").read_text())
    catalog["061_foam_brick"]["description"] = "a sponge"
    (here / "objs" / "catalog.json").write_text(json.dumps(catalog))
    refused(here / "objs", "objects_sha256 differ")


def test_folders_from_before_resolved_paths_resume_by_their_scenes(
    tmp_path, monkeypatch, scene_cfg
):
    here, there = tmp_path / "here", tmp_path / "there"
    _objects_folder(here / "objs")
    _objects_folder(there / "objs")
    out = tmp_path / "scenes"
    small = scene_cfg(min_objects=1, max_objects=2)
    monkeypatch.chdir(here)
    generate(
        GenerateConfig(out=out, count=1, objects_dir=Path("objs"), seed=1, scene=small),
        progress=False,
    )
    # as the folder was recorded before: --objects-dir as typed, no catalog SHA-256
    saved = json.loads((out / "config.json").read_text())
    saved["config"]["objects_dir"] = "objs"
    del saved["config"]["objects_sha256"]
    (out / "config.json").write_text(json.dumps(saved))
    # typed the same in another directory: the scene files name here/objs, so refused
    monkeypatch.chdir(there)
    cfg = GenerateConfig(out=out, count=2, objects_dir=Path("objs"), seed=1, scene=small)
    with pytest.raises(SeededGraspError, match="objects_dir differ"):
        generate(cfg, progress=False)
    assert [p.name for p in list_dir(out)] == ["scene_00000.npz"]
    # the folder the scenes were made from resumes, and is recorded resolved from now on
    cfg = GenerateConfig(out=out, count=2, objects_dir=here / "objs", seed=1, scene=small)
    summary = generate(cfg, progress=False)
    assert summary["existing"] == 1 and summary["written"] + len(summary["dropped"]) == 1
    saved = json.loads((out / "config.json").read_text())["config"]
    assert saved["objects_dir"] == str((here / "objs").resolve()) and saved["objects_sha256"]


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
