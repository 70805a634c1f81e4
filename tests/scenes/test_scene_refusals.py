"""Scene files that load but are not what they claim, and checks that trust names
(issue 16, classes 3, 4 and 7): each is one SeededGraspError line naming the file."""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scene_fixtures import N, tiny_arrays, tiny_meta, write_tiny

from seededgrasp.cli import main
from seededgrasp.errors import SeededGraspError
from seededgrasp.scenes import list_dir, load
from seededgrasp.scenes.format import scene_name, scene_ok
from shared_helpers import refused

FUZZ = settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


def _raw_npz(path: Path, meta_obj, arrays: dict | None = None) -> Path:
    """An .npz with ``meta`` holding any JSON value (write_scene only writes objects)."""
    a = {**tiny_arrays(), **(arrays or {})}
    a["meta"] = np.frombuffer(json.dumps(meta_obj).encode(), np.uint8)
    np.savez(path, **a)
    return path


def test_the_tiny_fixture_loads(tmp_path):
    scene = load(write_tiny(tmp_path / "ok.npz"))
    assert scene.points.shape == (N, 3) and len(scene.cameras) == 5 and len(scene.objects) == 2


@pytest.mark.parametrize(
    ("meta", "match"),
    [
        ([1, 2, 3], "metadata that are a JSON list, not an object"),
        ("scene", "metadata that are a JSON str"),
        (None, "metadata that are a JSON NoneType"),
        (7, "metadata that are a JSON int"),
    ],
)
def test_metadata_that_is_not_an_object(tmp_path, meta, match):
    refused(load, _raw_npz(tmp_path / "m.npz", meta), match)


ZERO = {
    "points": np.zeros((0, 3), np.float32),
    "normals": np.zeros((0, 3), np.float32),
    "curvature": np.zeros(0, np.float32),
    "labels": np.zeros(0, np.int16),
    "point_view": np.zeros(0, np.int8),
}


def _cams(names):
    return [{"name": n, "width": 4, "height": 4} for n in names]


@pytest.mark.parametrize(
    ("arrays", "meta", "match"),
    [
        (ZERO, {"num_points": 0}, "holds no points"),
        ({}, {"cameras": []}, r"has cameras \[\], expected"),
        ({}, {"cameras": _cams(["north", "east", "south", "west"])}, "4 views \\+ BEV"),
        ({}, {"cameras": {"bev": 1}}, "not a list of cameras"),
        ({}, {"cameras": [{"name": "bev"}] * 5}, "has cameras"),
        ({}, {"objects": []}, "lists no objects"),
        ({}, {"objects": ["box_0", "box_1"]}, "object 0 of the metadata lacks"),
        ({}, {"objects": [{**tiny_meta()["objects"][0], "pos": "here"}] * 2}, "wrong type"),
        ({}, {"table": {}}, "no plane"),
        ({}, {"table": [0, 0, 1, 0]}, "no plane"),
        ({}, {"num_points": "16"}, "'num_points' is '16', not an integer"),
        ({}, {"seed": 1.5}, "'seed' is 1.5"),
        ({}, {"object_set": ["a"]}, "object_set"),
    ],
)
def test_files_that_load_but_are_not_scenes(tmp_path, arrays, meta, match):
    refused(load, write_tiny(tmp_path / "s.npz", arrays, meta), match)


def test_camera_without_size(tmp_path):
    cams = tiny_meta()["cameras"]
    cams[4] = {"name": "bev", "width": 0, "height": 8}
    refused(load, write_tiny(tmp_path / "c.npz", meta={"cameras": cams}), "camera bev has no valid")


def test_entry_that_is_not_an_array(tmp_path):
    path = write_tiny(tmp_path / "x.npz")
    with zipfile.ZipFile(path, "a") as zf:
        zf.writestr("extra", b"raw bytes, not an .npy")
    refused(load, path, r"entries that are not arrays \(extra\)")


@pytest.mark.parametrize(
    ("content", "match"),
    [
        (b"", "the file is empty"),
        (b"0.1 0.2 0.3\n0.4 0.5 0.6\n", "not a .npz archive"),
        (b"ply\nformat ascii 1.0\nend_header\n", "it is a .ply file"),
    ],
)
def test_other_files_named_as_scenes(tmp_path, content, match):
    path = tmp_path / "cloud.xyz"
    path.write_bytes(content)
    msg = refused(load, path, match)
    assert "pickle" not in msg and "predict" in msg


def test_a_single_npy_is_named_as_such(tmp_path):
    path = tmp_path / "cloud.npz"
    buf = io.BytesIO()
    np.save(buf, np.zeros((4, 3)))
    path.write_bytes(buf.getvalue())
    assert "pickle" not in refused(load, path, "single .npy array")


def test_a_folder_is_not_called_missing(tmp_path):
    msg = refused(load, tmp_path, "is a folder, not a file")
    assert "does not exist" not in msg
    with pytest.raises(SeededGraspError, match="does not exist"):
        load(tmp_path / "nope.npz")
    f = tmp_path / "f.txt"
    f.write_text("x")
    with pytest.raises(SeededGraspError, match="is a file, not a folder"):
        list_dir(f)
    with pytest.raises(SeededGraspError, match=r"f.txt is a file, not a folder"):
        load(f / "scene_00000.npz")


def test_truncated_files_are_refused_at_every_length(tmp_path):
    good = write_tiny(tmp_path / "good.npz").read_bytes()
    bad = tmp_path / "cut.npz"
    for n in sorted({0, 1, 2, 10, 100, len(good) // 3, len(good) // 2, len(good) - 1}):
        bad.write_bytes(good[:n])
        with pytest.raises(SeededGraspError) as err:
            load(bad)
        assert "\n" not in str(err.value)
        assert not scene_ok(bad)


@FUZZ
@given(data=st.data())
def test_fuzzed_scene_files_are_one_error_line_or_a_scene(tmp_path, data):
    good = write_tiny(tmp_path / "good.npz").read_bytes()
    mode = data.draw(st.sampled_from(["truncate", "flip", "random"]))
    if mode == "truncate":
        blob = good[: data.draw(st.integers(0, len(good)))]
    elif mode == "flip":
        blob = bytearray(good)
        for _ in range(data.draw(st.integers(1, 8))):
            i = data.draw(st.integers(0, len(blob) - 1))
            blob[i] = data.draw(st.integers(0, 255))
        blob = bytes(blob)
    else:
        blob = data.draw(st.binary(max_size=2048))
    path = tmp_path / "fuzz.npz"
    path.write_bytes(blob)
    try:
        load(path)
    except SeededGraspError as exc:
        assert "\n" not in str(exc) and str(path) in str(exc)


@FUZZ
@given(
    meta=st.recursive(
        st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=5),
        lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=5), c, max_size=4),
        max_leaves=12,
    ),
    key=st.sampled_from(["objects", "cameras", "table", "num_points", "seed", "object_set"]),
)
def test_fuzzed_metadata_fields_are_one_error_line_or_a_scene(tmp_path, meta, key):
    path = write_tiny(tmp_path / "meta.npz", meta={key: meta})
    try:
        scene = load(path)
    except SeededGraspError as exc:
        assert "\n" not in str(exc)
    else:
        repr(scene)  # a scene that loads is fully usable


def test_scene_resume_redoes_an_empty_or_truncated_file(tmp_path, monkeypatch):
    """`scenes generate` rerun: a file that does not read back is made again, not trusted."""
    import seededgrasp.scenes.generate as gen

    made: list[int] = []

    def fake_make(objects, set_name, seed, index, cfg):
        made.append(index)
        return gen.Made(index, tiny_arrays(), {**tiny_meta(), "index": index}, [], {})

    monkeypatch.setattr(gen, "make_scene", fake_make)
    cfg = gen.GenerateConfig(out=tmp_path, count=3, objects="procedural")
    gen.generate(cfg, progress=False)
    assert made == [0, 1, 2]
    good = (tmp_path / scene_name(2)).read_bytes()
    (tmp_path / scene_name(0)).write_bytes(b"")
    (tmp_path / scene_name(2)).write_bytes(good[: len(good) // 2])
    made.clear()
    summary = gen.generate(cfg, progress=False)
    assert made == [0, 2] and summary["existing"] == 1 and summary["written"] == 2
    assert all(scene_ok(tmp_path / scene_name(i)) for i in range(3))


def test_a_scene_made_with_other_settings_is_refused_on_resume(tmp_path, monkeypatch):
    """Each scene file carries the digest of the settings that made it: one copied in from a
    run with another seed is refused by name (neither kept nor overwritten); a file from
    before the digest is kept, as its folder's config.json vouched for it."""
    import shutil

    import seededgrasp.scenes.generate as gen
    from seededgrasp.io import settings_digest
    from seededgrasp.scenes.format import read_scene

    def fake_make(objects, set_name, seed, index, cfg):
        return gen.Made(index, tiny_arrays(), {**tiny_meta(), "index": index}, [], {})

    monkeypatch.setattr(gen, "make_scene", fake_make)
    mine, other = (gen.GenerateConfig(tmp_path / n, 2, seed=s) for n, s in (("a", 0), ("b", 1)))
    for cfg in (mine, other):
        gen.generate(cfg, progress=False)
    digest = read_scene(mine.out / scene_name(0))[1]["settings"]
    assert digest == settings_digest(mine, gen.RESUME_MAY_CHANGE)
    assert digest != read_scene(other.out / scene_name(0))[1]["settings"]
    copied = mine.out / scene_name(1)
    shutil.copy(other.out / scene_name(1), copied)
    before = copied.read_bytes()
    with pytest.raises(SeededGraspError, match=f"{copied} was made with other settings"):
        gen.generate(mine, progress=False)
    assert copied.read_bytes() == before
    arrays, meta = read_scene(copied)
    write_tiny(copied, arrays, {k: v for k, v in meta.items() if k != "settings"})
    assert gen.generate(mine, progress=False)["existing"] == 2


def test_cli_no_progress_leaves_stderr_empty(tmp_path, monkeypatch, capsys):
    """`scenes generate --no-progress` (logs, batch jobs): no bar on stderr; the summary
    line still on stdout. Without it the bar is there."""
    import seededgrasp.scenes.generate as gen

    def fake_make(objects, set_name, seed, index, cfg):
        return gen.Made(index, tiny_arrays(), {**tiny_meta(), "index": index}, [], {})

    monkeypatch.setattr(gen, "make_scene", fake_make)
    for flags, bar in ((["--no-progress"], False), ([], True)):
        out = tmp_path / str(bar)
        with pytest.raises(SystemExit) as code:
            main(["scenes", "generate", "--out", str(out), "--count", "2", *flags])
        got = capsys.readouterr()
        assert code.value.code == 0, got.err
        assert got.out.startswith("2 scene(s) written, 0 already there")
        assert ("scenes: 100%" in got.err) is bar, got.err


def test_cli_names_the_file_and_exits_2(tmp_path, capsys):
    path = _raw_npz(tmp_path / "list.npz", [1, 2])
    with pytest.raises(SystemExit) as code:
        main(["scenes", "show", str(path), "--out", str(tmp_path / "x.png")])
    assert code.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: scene file") and "JSON list" in err[0]
    assert not (tmp_path / "x.png").exists()
