"""The scene file and loader: pixel <-> point on real scenes, the rebuilt world, refusals, show."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import tyro
from PIL import Image

from seededgrasp.errors import SeededGraspError
from seededgrasp.scenes import list_dir, load
from seededgrasp.scenes.cli import COMMANDS
from seededgrasp.scenes.format import read_scene, write_scene


def _scenes(*dirs):
    return [load(p) for d in dirs for p in list_dir(d)]


def test_bev_pixel_at_each_object_centroid_maps_back_onto_it(proc_dir, ycb_dir):
    checked = 0
    for scene in _scenes(proc_dir, ycb_dir):
        objects = scene.object_set()
        for o in scene.objects:
            centroid = o.pose[:3, :3] @ objects.get(o.id).surface.centroid + o.pose[:3, 3]
            y, x = scene.point_to_pixel(centroid)
            if not (0 <= y < 1000 and 0 <= x < 1000):
                continue
            row, col = int(y / 1000 * 512), int(x / 1000 * 512)
            if scene.bev_labels[row, col] != o.label:
                continue  # hidden under another object (or the centroid misses a ring)
            hit = scene.pixel_to_point(y, x)
            assert hit.label == o.label, (scene, o.name)
            assert scene.object_of(hit.label) is o
            checked += 1
    assert checked >= 5


def test_pixel_point_pixel_round_trip(proc_dir):
    scene = load(list_dir(proc_dir)[0])
    rng = np.random.default_rng(0)
    rows, cols = np.nonzero(scene.bev_labels >= 0)
    pick = rng.choice(len(rows), size=40, replace=False)
    for r, c in zip(rows[pick], cols[pick], strict=True):
        y, x = (r + 0.5) / 512 * 1000, (c + 0.5) / 512 * 1000
        hit = scene.pixel_to_point(y, x)
        assert hit.label == scene.bev_labels[r, c]
        np.testing.assert_allclose(scene.point_to_pixel(hit.surface), [y, x], atol=1e-3)
        assert hit.distance < 0.03  # the snapped cloud point is near the surface hit
    # cloud points the BEV camera sees come back to themselves: point -> pixel -> point
    yx = scene.point_to_pixel(scene.points)
    cam = scene.bev_camera
    _, z = cam.project(scene.points)
    back = 0
    for i in rng.choice(len(scene.points), size=300, replace=False):
        r, c = (yx[i] / 1000 * 512).astype(int)
        if not (0 <= r < 512 and 0 <= c < 512) or abs(scene.bev_depth[r, c] - z[i]) > 1e-3:
            continue  # occluded in the BEV image
        if scene.bev_labels[r, c] != scene.labels[i]:
            continue
        back += 1
        assert scene.pixel_to_point(*yx[i]).index == i
    assert back >= 20


def test_rebuilt_world_holds_the_objects_at_rest(proc_dir):
    scene = load(list_dir(proc_dir)[1])
    model = scene.build_world(cameras=True).compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for o in scene.objects:
        b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"obj{o.label}")
        np.testing.assert_allclose(data.xpos[b], o.pos, atol=1e-12)
    start = data.xpos.copy()
    mujoco.mj_step(model, data, nstep=int(0.5 / model.opt.timestep))
    assert np.abs(data.xpos - start).max() < 5e-3  # they settled there: nothing moves
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "cam_bev") >= 0


def _rewrite(src, dst, arrays=None, meta=None, drop=()):
    a, m = read_scene(src)
    a.update(arrays or {})
    m.update(meta or {})
    for k in drop:
        a.pop(k)
    write_scene(dst, a, m)
    return dst


def test_loader_refuses_bad_files(proc_dir, tmp_path):
    src = list_dir(proc_dir)[0]
    pts = load(src).points.copy()
    pts[3, 1] = np.nan
    cases = {
        "schema_version 99": _rewrite(src, tmp_path / "v.npz", meta={"schema_version": 99}),
        "NaN": _rewrite(src, tmp_path / "n.npz", arrays={"points": pts}),
        "lacks array": _rewrite(src, tmp_path / "m.npz", drop=("normals",)),
        "dtype": _rewrite(
            src, tmp_path / "d.npz", arrays={"labels": load(src).labels.astype(np.int64)}
        ),
        "sizes do not match": _rewrite(
            src, tmp_path / "s.npz", arrays={"curvature": np.zeros(5, np.float32)}
        ),
    }
    (tmp_path / "junk.npz").write_text("not a zip")
    cases["not a .npz archive"] = tmp_path / "junk.npz"
    cases["does not exist"] = tmp_path / "missing.npz"
    for message, path in cases.items():
        with pytest.raises(SeededGraspError, match=message) as err:
            load(path)
        assert "\n" not in str(err.value)
    # an untouched rewrite loads
    assert load(_rewrite(src, tmp_path / "ok.npz")).points.shape == (2048, 3)


def test_list_dir_ignores_other_files(proc_dir, tmp_path):
    assert all(p.name.startswith("scene_") for p in list_dir(proc_dir))
    assert (proc_dir / "config.json").is_file() and (proc_dir / "summary.json").is_file()
    assert list_dir(tmp_path) == []
    with pytest.raises(SeededGraspError, match="does not exist"):
        list_dir(tmp_path / "nope")


def test_show_writes_a_picture(proc_dir, tmp_path, capsys):
    out = tmp_path / "scene.png"
    tyro.extras.subcommand_cli_from_dict(
        COMMANDS, args=["show", str(list_dir(proc_dir)[0]), "--out", str(out)]
    )
    img = Image.open(out)
    assert img.size[0] > 1000 and img.size[1] > 500
    arr = np.asarray(img.convert("RGB"))
    assert arr.std() > 10  # not blank
    assert str(out) in capsys.readouterr().out
