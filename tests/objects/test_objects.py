"""Objects: sets, folders, catalog errors, MuJoCo bodies, and a drop test on the table."""

from __future__ import annotations

import json
import shutil

import mujoco
import numpy as np
import pytest

from seededgrasp import objects, sim
from seededgrasp.assets import root
from seededgrasp.errors import SeededGraspError
from seededgrasp.objects.folder import read_obj_blocks

YCB = root() / "objects" / "ycb"


def test_procedural_set_has_identity_and_mass():
    s = objects.load_set("procedural")
    assert len(s) >= 10
    names = {o.name for o in s}
    assert "white mug" in names
    for o in s:
        assert o.description and len(o.rgb) == 3
        assert 0.01 < o.mass < 1.0, (o.id, o.mass)
        assert o.extents.min() > 0.01


def test_ycb_split_is_disjoint_and_covers_folder():
    train, held = objects.load_set("ycb-train"), objects.load_set("ycb-eval")
    assert set(train.ids).isdisjoint(held.ids)
    assert set(train.ids) | set(held.ids) == set(objects.load_set("ycb").ids)
    assert set(held.ids) == set(objects.eval_ids())
    assert len(held) == 16 and len(train) == 50


def test_vhacd_blocks_become_separate_convex_hulls():
    blocks = read_obj_blocks(YCB / "025_mug" / "collision_vhacd.obj")
    n_o = sum(
        1 for line in (YCB / "025_mug" / "collision_vhacd.obj").open() if line.startswith("o ")
    )
    assert len(blocks) == n_o == 54
    mug = objects.load_set("ycb").get("025_mug")
    assert len(mug.collision) == 54 and len(mug.visual) == 1
    # each hull is (nearly) convex: its volume equals the volume of its own convex hull
    import trimesh

    for v, f in blocks[:5]:
        m = trimesh.Trimesh(v, f)
        assert m.volume == pytest.approx(m.convex_hull.volume, rel=0.05)


@pytest.mark.parametrize(
    ("set_name", "oid"),
    [
        ("ycb", "006_mustard_bottle"),
        ("ycb", "025_mug"),
        ("procedural", "p05_white_mug"),
        ("procedural", "p02_blue_can"),
    ],
)
def test_dropped_object_comes_to_rest_on_table(set_name, oid):
    obj = objects.load_set(set_name).get(oid)
    spec = sim.new_world()
    objects.add_object(spec, obj, "obj", pos=[0.0, 0.0, 0.2], quat=[0.9, 0.3, 0.2, 0.1])
    model = spec.compile()
    data = mujoco.MjData(model)
    assert sim.settle(model, data, max_time=5.0), "object did not come to rest"
    T = sim.body_pose(model, data, "obj")
    verts = obj.collision_mesh.vertices @ T[:3, :3].T + T[:3, 3]
    # resting on the table: lowest point at the table top (no sinking, no floating)
    assert abs(verts[:, 2].min()) < 2e-3
    # no explosion: stayed near where it was dropped, with finite state
    assert np.linalg.norm(T[:2, 3]) < 0.15
    assert np.isfinite(data.qpos).all()


def test_folder_set_and_errors(tmp_path):
    folder = tmp_path / "mine"
    (folder / "025_mug").mkdir(parents=True)
    shutil.copy(YCB / "025_mug" / "textured.obj", folder / "025_mug")
    # no catalog.json -> clear error naming the file
    with pytest.raises(SeededGraspError, match="catalog.json"):
        objects.load_set(folder)
    (folder / "catalog.json").write_text(
        json.dumps({"025_mug": {"name": "cup", "description": "my cup", "rgb": [1, 0, 0]}})
    )
    s = objects.load_set(folder)
    assert s.ids == ["025_mug"]
    cup = s.get("025_mug")
    assert cup.name == "cup" and len(cup.collision) == 1  # hull of the mesh without V-HACD
    with pytest.raises(SeededGraspError, match="unknown object id 'nope'.*025_mug"):
        s.get("nope")
    (folder / "catalog.json").write_text(json.dumps({"025_mug": {"name": "cup"}}))
    with pytest.raises(SeededGraspError, match="lacks description, rgb"):
        objects.load_set(folder)


def test_unknown_set_lists_valid_names():
    with pytest.raises(SeededGraspError, match="ycb-train.*procedural"):
        objects.load_set("kitchen")


def test_objects_render_in_catalog_colour():
    obj = objects.load_set("procedural").get("p01_red_box")
    spec = sim.new_world()
    objects.add_object(spec, obj, "obj", pos=[0, 0, 0.05], free=False)
    model = spec.compile()
    gid = [g for g in range(model.ngeom) if model.geom_bodyid[g] == 1]
    assert gid and all(np.allclose(model.geom_rgba[g][:3], obj.rgb) for g in gid)


def test_sets_are_shared_per_process_until_the_catalog_changes(tmp_path):
    assert objects.load_set("ycb-eval") is objects.load_set("ycb-eval")
    assert objects.load_set("procedural") is objects.load_set("procedural")
    folder = tmp_path / "mine"
    (folder / "025_mug").mkdir(parents=True)
    shutil.copy(YCB / "025_mug" / "textured.obj", folder / "025_mug")
    entry = {"name": "cup", "description": "my cup", "rgb": [1, 0, 0]}
    (folder / "catalog.json").write_text(json.dumps({"025_mug": entry}))
    first = objects.load_set(folder)
    assert objects.load_set(folder) is first
    (folder / "catalog.json").write_text(json.dumps({"025_mug": dict(entry, name="big cup")}))
    second = objects.load_set(folder)
    assert second is not first and second.entry("025_mug")["name"] == "big cup"
