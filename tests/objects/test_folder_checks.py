"""A user's object folder: every catalog field is checked when the catalog is read, every mesh
when it is loaded, and each mistake is one line naming the file and the key (never a
traceback, never a silently dropped object)."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import trimesh

from seededgrasp import cli, objects
from seededgrasp.assets import root
from seededgrasp.errors import SeededGraspError
from seededgrasp.objects.spec import ObjectSpec, Part

YCB = root() / "objects" / "ycb"
GOOD = {"name": "box", "description": "a small box", "rgb": [0.1, 0.2, 0.3]}
BOX_MM = (50.0, 40.0, 60.0)  # a 5 x 4 x 6 cm box written in millimetres


def make_folder(tmp_path: Path, catalog: dict, extents=(0.05, 0.04, 0.06)) -> Path:
    """A folder with ``catalog`` and a box mesh ``my_box/textured.obj`` of ``extents``."""
    folder = tmp_path / "mine"
    (folder / "my_box").mkdir(parents=True)
    trimesh.creation.box(extents=extents).export(folder / "my_box" / "textured.obj")
    (folder / "catalog.json").write_text(json.dumps(catalog))
    return folder


def refusal(func, *args) -> str:
    """The message of the SeededGraspError ``func(*args)`` raises; it is one line."""
    with pytest.raises(SeededGraspError) as err:
        func(*args)
    msg = str(err.value)
    assert "\n" not in msg, msg
    return msg


def list_cli(folder: Path, capsys) -> tuple[int, str, str]:
    """``seededgrasp objects list FOLDER``: exit code, stdout, stderr."""
    with pytest.raises(SystemExit) as ex:
        cli.main(["objects", "list", str(folder)])
    out = capsys.readouterr()
    return ex.value.code, out.out, out.err


@pytest.mark.parametrize(
    ("entry", "expected"),
    [
        (5, "entry 'my_box' must be an object like"),
        ("name description rgb", "entry 'my_box' must be an object like.*not \"name descr"),
        (dict(GOOD, rgb="red"), '"rgb" must be a list of three numbers in \\[0, 1\\].*not "red"'),
        (dict(GOOD, rgb=[1, 2]), '"rgb" must be .*not \\[1, 2\\]'),
        (dict(GOOD, rgb=[2, 0, 0]), '"rgb" must be .*not \\[2, 0, 0\\]'),
        (dict(GOOD, rgb=[0.5, None, 0]), '"rgb" must be'),
        (dict(GOOD, scale="mm"), '"scale" must be a number > 0 .*0.001.*not "mm"'),
        (dict(GOOD, scale=0), '"scale" must be a number > 0 .*not 0$'),
        (dict(GOOD, scale=-1), '"scale" must be a number > 0'),
        (dict(GOOD, scale=True), '"scale" must be a number > 0 .*not true'),
        (dict(GOOD, density=-5), '"density" must be a number > 0 \\(kg/m\\^3.*not -5'),
        (dict(GOOD, density=0), '"density" must be a number > 0'),
        (dict(GOOD, density="heavy"), '"density" must be a number > 0'),
        (dict(GOOD, name=""), '"name" must be a non-empty string'),
        (dict(GOOD, description=7), '"description" must be a non-empty string, not 7'),
        (dict(GOOD, scael=0.001), "unknown key 'scael'; valid keys: .*scale"),
    ],
)
def test_bad_catalog_entries_are_refused_when_the_catalog_is_read(
    tmp_path, capsys, entry, expected
):
    folder = make_folder(tmp_path, {"my_box": entry})
    msg = refusal(objects.load_set, folder)
    assert msg.startswith(f"{folder / 'catalog.json'}: entry 'my_box'"), msg
    assert re.search(expected, msg), msg
    # `objects list` refuses the same folder in one line, exit 2, and lists nothing
    code, out, err = list_cli(folder, capsys)
    assert code == 2 and out == ""
    assert err.strip() == f"error: {msg}" and "Traceback" not in err


@pytest.mark.parametrize("oid", ["my box", "-my_box", ".my_box", "../my_box"])
def test_ids_that_are_not_plain_names_are_refused(tmp_path, oid):
    """An id names its folder and the dataset's files: the naming rule of grippers too."""
    folder = make_folder(tmp_path, {oid: GOOD})
    msg = refusal(objects.load_set, folder)
    assert f"object id {oid!r} must be the name of a sub-folder; use only letters" in msg, msg


def test_valid_optional_keys_are_used(tmp_path):
    folder = make_folder(tmp_path, {"my_box": dict(GOOD, density=1000, scale=2)})
    box = objects.load_set(folder).get("my_box")
    assert box.extents == pytest.approx([0.1, 0.08, 0.12])
    assert box.mass == pytest.approx(1000 * 0.1 * 0.08 * 0.12)


def test_objectspec_refuses_bad_colour_and_density_with_the_project_error():
    part = (Part("box", size=(0.02, 0.02, 0.02)),)
    with pytest.raises(SeededGraspError, match=r"'cube': rgb must be three values .*\[2.0, 0.0"):
        ObjectSpec("cube", "cube", "a cube", (2.0, 0.0, 0.0), "test", part)
    with pytest.raises(SeededGraspError, match="'cube': rgb"):
        ObjectSpec("cube", "cube", "a cube", (1.0, 0.0), "test", part)
    with pytest.raises(SeededGraspError, match="'cube': density must be > 0, not -5"):
        ObjectSpec("cube", "cube", "a cube", (1.0, 0.0, 0.0), "test", part, density=-5.0)


def test_catalog_id_without_a_folder_is_refused_not_dropped(tmp_path, capsys):
    folder = make_folder(tmp_path, {"my_box": GOOD, "ghost": GOOD})
    msg = refusal(objects.load_set, folder)
    assert f"lists 'ghost' but its folder {folder / 'ghost'} does not exist" in msg
    assert "remove 'ghost' from catalog.json" in msg
    code, out, err = list_cli(folder, capsys)
    assert code == 2 and out == "" and "'ghost'" in err
    # a folder without its mesh is refused too, naming the mesh file
    (folder / "ghost").mkdir()
    msg = refusal(objects.load_set, folder)
    assert f"lists 'ghost' but {folder / 'ghost' / 'textured.obj'} does not exist" in msg
    # with the mesh in place both objects are listed
    shutil.copy(folder / "my_box" / "textured.obj", folder / "ghost")
    assert objects.load_set(folder).ids == ["ghost", "my_box"]


def test_builtin_ycb_set_keeps_only_the_downloaded_objects(tmp_path, monkeypatch):
    """``assets download --only objects/ycb/<id>`` gives the full catalog and a few folders."""
    fake = tmp_path / "assets"
    (fake / "grippers").mkdir(parents=True)
    ycb = fake / "objects" / "ycb"
    ycb.mkdir(parents=True)
    shutil.copy(YCB / "catalog.json", ycb)
    held_out = objects.eval_ids()[0]
    for oid in ("025_mug", held_out):
        (ycb / oid).symlink_to(YCB / oid)
    monkeypatch.setenv("SEEDEDGRASP_ASSETS", str(fake))
    assert len(json.loads((ycb / "catalog.json").read_text())) > 2
    assert objects.load_set("ycb").ids == sorted(["025_mug", held_out])
    assert objects.load_set("ycb-eval").ids == [held_out]
    assert objects.load_set("ycb-train").ids == ["025_mug"]


def _write_mesh(folder: Path, text: str) -> Path:
    mesh = folder / "my_box" / "textured.obj"
    mesh.write_text(text)
    return mesh


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("", "has no triangles \\(empty, or not a Wavefront OBJ"),
        ("this is not an obj\n", "has no triangles"),
        ("v 0 0 0\nv 0 0 1\nv 0 1 0\nv 1 0 0\n", "has no triangles"),  # points, no faces
        ("v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nf 1 2 3\n", "is flat \\(3 vertices in one plane\\)"),
        ("v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nv 0.05 0.05 0\nf 1 2 3\nf 2 4 3\n", "is flat"),
        ("v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nf 1 2 9\n", "is not a readable OBJ mesh"),
        ("v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nv 0 0 nan\nf 1 2 3\nf 1 2 4\n", "non-finite"),
    ],
)
def test_unusable_meshes_are_refused_naming_the_file(tmp_path, capsys, text, expected):
    folder = make_folder(tmp_path, {"my_box": GOOD})
    mesh = _write_mesh(folder, text)
    s = objects.load_set(folder)  # the catalog itself is fine: listing stays cheap
    assert s.ids == ["my_box"]
    msg = refusal(s.get, "my_box")
    assert msg.startswith(f"object 'my_box': {mesh} "), msg
    assert re.search(expected, msg), msg


def test_broken_collision_file_is_refused_naming_it(tmp_path):
    folder = make_folder(tmp_path, {"my_box": GOOD})
    col = folder / "my_box" / "collision_vhacd.obj"
    col.write_text("o hull0\nv 0 0 0\nv 1 0 x\nf 1 2 1\n")
    msg = refusal(objects.load_set(folder).get, "my_box")
    assert msg.startswith(f"object 'my_box': {col} is not a readable OBJ of convex pieces")
    col.write_text("o hull0\nv 0 0 0\nv 0.01 0 0\nv 0 0.01 0\nf 1 2 3\n")
    msg = refusal(objects.load_set(folder).get, "my_box")
    assert "holds no convex piece with 4 or more vertices" in msg and "delete it" in msg


def test_millimetre_mesh_without_scale_is_refused_with_a_hint(tmp_path):
    folder = make_folder(tmp_path, {"my_box": GOOD}, extents=BOX_MM)
    msg = refusal(objects.load_set(folder).get, "my_box")
    assert "is 50 x 40 x 60 m (scale 1), over 1 m across" in msg
    assert f"set \"scale\": 0.001 for 'my_box' in {folder / 'catalog.json'}" in msg
    # the suggested fix works: the object is 5 x 4 x 6 cm
    (folder / "catalog.json").write_text(json.dumps({"my_box": dict(GOOD, scale=0.001)}))
    box = objects.load_set(folder).get("my_box")
    assert box.extents == pytest.approx([0.05, 0.04, 0.06])
    assert box.mass == pytest.approx(400 * 0.05 * 0.04 * 0.06)


def test_scale_that_shrinks_a_metre_mesh_to_specks_is_refused(tmp_path):
    folder = make_folder(tmp_path, {"my_box": dict(GOOD, scale=0.001)})
    msg = refusal(objects.load_set(folder).get, "my_box")
    assert "is 5e-05 x 4e-05 x 6e-05 m (scale 0.001), under 5 mm across" in msg
    assert 'check "scale"' in msg


@pytest.mark.parametrize("oid", ["062_dice", "059_chain"])  # the smallest and largest YCB
def test_builtin_ycb_extremes_pass_the_size_check(oid):
    obj = objects.load_set("ycb").get(oid)
    assert 0.005 < obj.surface.extents.max() < 1.0
    assert np.isfinite(obj.mass) and obj.mass > 0
