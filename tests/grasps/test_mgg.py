"""MGG grasp files: round trip, MGG's own layout, joint order, import into the store, and
the refusal of malformed files and unsafe names (one error line, exit 2, nothing written)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import tyro

from seededgrasp.cli import main
from seededgrasp.dataset import schema
from seededgrasp.dataset.mgg import import_mgg
from seededgrasp.dataset.store import read_shard, shard_info, write_shard
from seededgrasp.errors import SeededGraspError
from seededgrasp.grasps.cli import COMMANDS
from seededgrasp.grasps.mgg import (
    MggGrasps,
    from_midair,
    read_mgg,
    to_midair,
    write_mgg,
)
from seededgrasp.grippers import load


def mgg_doc(n: int = 6, j: int = 16, gripper: str = "Allegro") -> dict:
    """A file laid out as MGG's toolkit writes one after simulating (manager.save_json)."""
    rng = np.random.default_rng(3)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    pose = np.concatenate([rng.normal(0, 0.1, (n, 3)), q], axis=1)
    return {
        "gripper": gripper,
        "object_id": "025_mug",
        "pose": pose.tolist(),
        "dofs": rng.uniform(0, 1, (n, j)).tolist(),
        "final_dofs": rng.uniform(0, 1, (n, j)).tolist(),
        "test_type": "axes_forces",
        "controller": "transfer_default",
        "test_duration": 6.0,
        "result_time": [6.0] * n,
        "result": [1.0, 0.0] * (n // 2),
        "runtime": 12.5,
        "physics_dt": 1 / 120,
        "timestamp": 1700000000.0,
    }


def test_round_trip_write_read_is_exact(tmp_path):
    rng = np.random.default_rng(0)
    g = MggGrasps(
        "allegro",
        "025_mug",
        rng.normal(size=(5, 7)),
        rng.normal(size=(5, 16)),
        np.array([1, 0, 1, 1, 0], bool),
        rng.random((5, 6)) < 0.5,
        {"test_type": "axes_forces", "physics_dt": 0.002},
        np.full((5, 16), 0.5),
    )
    path = write_mgg(tmp_path / "g.json", g)
    doc = json.loads(path.read_text())
    assert doc["gripper"] == "Allegro" and doc["object_id"] == "025_mug"  # MGG's names
    assert doc["result"] == [1, 0, 1, 1, 0] and len(doc["pose"][0]) == 7
    back = read_mgg(path)
    assert (back.gripper, back.object_id) == ("allegro", "025_mug")
    np.testing.assert_array_equal(back.pose, g.pose)
    np.testing.assert_array_equal(back.dofs, g.dofs)
    np.testing.assert_array_equal(back.passed, g.passed)
    np.testing.assert_array_equal(back.axis_pass, g.axis_pass)
    assert back.extra == g.extra
    np.testing.assert_array_equal(back.final_dofs, g.final_dofs)
    write_mgg(tmp_path / "again.json", back)
    assert (tmp_path / "again.json").read_text() == path.read_text()


def test_reads_mgg_layout_and_keeps_its_fields(tmp_path):
    doc = mgg_doc()
    doc["object_ID"] = doc.pop("object_id")  # the docs' spelling
    (tmp_path / "m.json").write_text(json.dumps(doc))
    g = read_mgg(tmp_path / "m.json")
    assert g.object_id == "025_mug" and g.gripper == "allegro" and len(g) == 6
    np.testing.assert_array_equal(g.passed, [True, False] * 3)
    assert g.axis_pass is None
    for k in ("test_type", "controller", "runtime", "physics_dt", "timestamp"):
        assert g.extra[k] == doc[k]
    np.testing.assert_array_equal(g.final_dofs, doc["final_dofs"])  # parsed once, on read
    # per-test results (one value per axis test) give the six flags and "passed" = all
    doc["result"] = [[1, 1, 1, 1, 1, 1], [1, 0, 1, 1, 1, 1]] * 3
    (tmp_path / "p.json").write_text(json.dumps(doc))
    g = read_mgg(tmp_path / "p.json")
    np.testing.assert_array_equal(g.passed, [True, False] * 3)
    assert g.axis_pass.shape == (6, 6) and not g.axis_pass[1, 1]


def test_joints_convert_from_isaac_order():
    allegro = load("allegro")
    doc = mgg_doc()
    g = MggGrasps(
        "allegro", "m", np.asarray(doc["pose"]), np.asarray(doc["dofs"]), np.ones(6, bool), None, {}
    )
    arrays = to_midair(g, allegro)  # no final_dofs: the dofs themselves
    # MGG's Allegro order is joints [0,12,4,8, 1,13,5,9, ...] of ours (assets README)
    isaac = [0, 12, 4, 8, 1, 13, 5, 9, 2, 14, 6, 10, 3, 15, 7, 11]
    np.testing.assert_array_equal(arrays["joints"][:, isaac], g.dofs)
    assert arrays["axis_pass"].all() and arrays["axis_pass"].shape == (6, 6)
    back = from_midair(arrays, "allegro", "m", allegro)
    np.testing.assert_array_equal(back.dofs, g.dofs)
    np.testing.assert_array_equal(back.final_dofs, g.dofs)  # the closed hand, written back
    for bad, match in (
        (np.ones((6, 15)), r"'final_dofs' has shape \(6, 15\); give one row per grasp"),
        (np.zeros((6, 15)), r"'final_dofs' has shape \(6, 15\)"),
        (np.full((6, 16), np.nan), "'final_dofs' holds NaN or infinite values"),
    ):
        g.final_dofs = bad
        with pytest.raises(SeededGraspError, match=match):
            to_midair(g, allegro)
    g.final_dofs = np.zeros((6, 16))  # all zeros: not recorded, the dofs are the joints
    np.testing.assert_array_equal(to_midair(g, allegro)["joints"][:, isaac], g.dofs)
    closed = np.asarray(doc["final_dofs"])
    old_style = MggGrasps(
        "allegro", "m", g.pose, g.dofs, g.passed, None, {"final_dofs": closed.tolist(), "x": 1}
    )
    assert old_style.extra == {"x": 1}
    np.testing.assert_array_equal(to_midair(old_style, allegro)["joints"][:, isaac], closed)


def test_import_into_store_and_export_again(tmp_path):
    files = []
    for name, j in (("Allegro", 16), ("robotiq_3finger", 11), ("franka_panda", 2)):
        f = tmp_path / f"{name}.json"
        f.write_text(json.dumps(mgg_doc(j=j, gripper=name)))
        files.append(f)
    out = tmp_path / "ds"
    tyro.extras.subcommand_cli_from_dict(
        COMMANDS, args=["import-mgg", *map(str, files), "--out", str(out)]
    )
    for name, f in zip(("allegro", "robotiq_3finger", "franka_panda"), files, strict=True):
        shard = out / schema.midair_path(name, "025_mug")
        info = shard_info(shard)
        assert info.rows == 6 and info.meta["source"] == f"mgg:{f.name}"
        a = read_shard(shard)
        doc = json.loads(f.read_text())
        gr = load(name)
        np.testing.assert_array_equal(a["pose"], doc["pose"])
        np.testing.assert_array_equal(gr.to_mgg(a["joints"]), doc["final_dofs"])  # closed hand
        np.testing.assert_array_equal(a["passed"], [True, False] * 3)
    exported = tmp_path / "exported"
    tyro.extras.subcommand_cli_from_dict(
        COMMANDS, args=["export-mgg", str(out), "--out", str(exported)]
    )
    g = read_mgg(exported / "Allegro-025_mug.json")
    np.testing.assert_array_equal(g.dofs, json.loads(files[0].read_text())["final_dofs"])
    np.testing.assert_array_equal(g.pose, json.loads(files[0].read_text())["pose"])
    assert import_mgg([exported / "Allegro-025_mug.json"], tmp_path / "ds2")


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda d: d.pop("pose"), "lacks"),
        (lambda d: d.pop("object_id"), "lacks"),
        (lambda d: d.update(pose=[p[:6] for p in d["pose"]]), "expected (N, 7)"),
        (lambda d: d.update(dofs=d["dofs"][:3]), "6 poses but 3 dofs"),
        (lambda d: d.update(result=[1]), "6 poses but 1 results"),
        (lambda d: d["pose"][0].__setitem__(0, float("nan")), "NaN"),
    ],
)
def test_bad_files_are_refused(tmp_path, change, message):
    doc = mgg_doc()
    change(doc)
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(doc))
    with pytest.raises(SeededGraspError, match=message.replace("(", r"\(").replace(")", r"\)")):
        read_mgg(f)


def test_not_json_is_refused(tmp_path):
    (tmp_path / "x.json").write_text("{nope")
    with pytest.raises(SeededGraspError, match="not valid JSON"):
        read_mgg(tmp_path / "x.json")
    with pytest.raises(SeededGraspError, match="cannot read"):
        read_mgg(tmp_path / "missing.json")


def run_cli(capsys, *args: str) -> tuple[int, str]:
    """``seededgrasp grasps ARGS``: its exit code and its stderr."""
    with pytest.raises(SystemExit) as e:
        main(["grasps", *args])
    return e.value.code, capsys.readouterr().err.strip()


def files_under(root) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


@pytest.mark.parametrize(
    "object_id", ["../../../escaped_obj", "a/b", "..", ".hidden", "a\\b", "/abs", "", "x y"]
)
def test_import_refuses_an_object_id_that_is_not_a_plain_name(tmp_path, capsys, object_id):
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(mgg_doc(j=2, gripper="franka_panda") | {"object_id": object_id}))
    out = tmp_path / "a" / "b" / "c" / "out"
    code, err = run_cli(capsys, "import-mgg", str(f), "--out", str(out))
    assert code == 2 and len(err.splitlines()) == 1, err
    assert err.startswith(f"error: MGG file {f}: object_id {object_id!r} is not a plain name")
    assert files_under(tmp_path) == {"bad.json"}  # nothing written, inside --out or outside


def test_import_refuses_a_gripper_that_is_not_a_plain_name(tmp_path, capsys):
    # read_mgg takes a gripper folder (synthesize writes one); as a shard folder it must be a name
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(mgg_doc(j=2, gripper="../franka_panda")))
    assert read_mgg(f).gripper == "../franka_panda"
    code, err = run_cli(capsys, "import-mgg", str(f), "--out", str(tmp_path / "d" / "out"))
    assert code == 2 and "\n" not in err
    assert err.startswith(f"error: MGG file {f}: gripper '../franka_panda' is not a plain name")
    assert files_under(tmp_path) == {"bad.json"}


@pytest.mark.parametrize(
    "change, key",
    [
        ({"object_id": 7}, "'object_id' must be a string, not a number (7)"),
        ({"object_ID": "../x"}, "object_ID '../x' is not a plain name"),
        ({"gripper": ["x"]}, "'gripper' must be a gripper name (e.g. 'franka_panda'), not a list"),
        ({"gripper": ""}, "'gripper' must be a gripper name"),
    ],
)
def test_gripper_and_object_must_be_strings_and_the_object_a_plain_name(tmp_path, change, key):
    doc = mgg_doc()
    if "object_ID" in change:
        doc.pop("object_id")
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(doc | change))
    with pytest.raises(SeededGraspError) as e:
        read_mgg(f)
    assert str(e.value).startswith(f"MGG file {f}: {key}")


N = 6  # mgg_doc's grasps
BAD_FIELDS = {
    "result_int": ({"result": 1}, "'result' must be one 1/0", "not a number (1)"),
    "result_str": ({"result": ["ok"] * N}, "'result' must be one 1/0", "holds strings (e.g. 'ok')"),
    "result_null": ({"result": None}, "'result' must be one 1/0", "not null"),
    "result_empty_lists": ({"result": [[]] * N}, "'result' holds empty lists", "per-test values"),
    "result_mixed": ({"result": [1, [1]] * 3}, "'result' mixes numbers and lists", "every grasp"),
    "result_ragged": ({"result": [[1, 1], [1]] * 3}, "'result' must be", "differ in length"),
    "result_nan": ({"result": [float("nan")] * N}, "'result' holds NaN", "finite"),
    "axis_short_rows": (
        {"axis_results": [[True] * 5] * N},
        "'axis_results' has shape (6, 5)",
        "6 rows of 6 true/false flags",
    ),
    "axis_few_rows": (
        {"axis_results": [[True] * 6] * 2},
        "'axis_results' has shape (2, 6)",
        "6 rows of 6",
    ),
    "axis_strings": (
        {"axis_results": [["no"] * 6] * N},
        "'axis_results' must be 6 rows",
        "strings",
    ),
    "axis_numbers": (
        {"axis_results": [[2] * 6] * N},
        "'axis_results' must hold only true/false",
        "1/0",
    ),
    "axes_order": (
        {"axes": ["+x", "-x", "-y", "+y", "-z", "+z"]},
        "'axes' must be ['-x', '+x'",
        "order of 'axis_results'",
    ),
    "pose_null": ({"pose": None}, "'pose' must be a list of number lists", "not null"),
    "pose_strings": ({"pose": [["1"] * 7] * N}, "'pose' must be a list of number lists", "strings"),
    "pose_bools": (
        {"pose": [[True] * 7] * N},
        "'pose' must be a list of number lists",
        "true/false",
    ),
    "pose_ragged": ({"pose": [[0.0] * 7, [0.0] * 6] * 3}, "'pose' must be", "differ in length"),
    "quat_zero": ({"pose": [[0.0] * 7] * N}, "'pose' has 6 of 6 quaternions", "unit quaternion"),
    "dofs_empty_rows": ({"dofs": [[]] * N}, "'dofs' has shape (6, 0)", "J >= 1"),
    "dofs_dict": ({"dofs": {"a": 1}}, "'dofs' must be a list of number lists", "an object"),
    "final_dofs_shape": (
        {"final_dofs": [[0.5] * 3] * N},
        "'final_dofs' has shape (6, 3)",
        "like 'dofs'",
    ),
    "final_dofs_str": ({"final_dofs": "closed"}, "'final_dofs' must be", "a string"),
}


@pytest.mark.parametrize("name", BAD_FIELDS)
def test_malformed_fields_are_refused_naming_file_key_and_want(tmp_path, name):
    change, start, want = BAD_FIELDS[name]
    f = tmp_path / f"{name}.json"
    f.write_text(json.dumps(mgg_doc() | change))
    with pytest.raises(SeededGraspError) as e:
        read_mgg(f)
    msg = str(e.value)
    assert msg.startswith(f"MGG file {f}: {start}") and want in msg and "\n" not in msg, msg


def test_zero_of_n_passed_stays_zero_and_flags_are_read_as_given(tmp_path):
    doc = mgg_doc()
    doc["result"] = [[0] * 6] * N  # every test failed: not 6 of 6 passed
    doc["axis_results"] = [[1, 0, 1, 0, 1, 0]] * N  # 1/0 flags as well as true/false
    doc["axes"] = ["-x", "+x", "-y", "+y", "-z", "+z"]
    (tmp_path / "m.json").write_text(json.dumps(doc))
    g = read_mgg(tmp_path / "m.json")
    assert not g.passed.any()
    np.testing.assert_array_equal(g.axis_pass, [[True, False] * 3] * N)
    doc["final_dofs"] = []  # not simulated yet: the dofs are the joints
    (tmp_path / "e.json").write_text(json.dumps(doc))
    assert read_mgg(tmp_path / "e.json").final_dofs is None


@pytest.mark.parametrize("name", ["result_int", "result_str", "axis_short_rows", "quat_zero"])
def test_import_of_a_malformed_file_is_one_error_line_and_exit_2(tmp_path, capsys, name):
    change, start, _ = BAD_FIELDS[name]
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(mgg_doc(j=2, gripper="franka_panda") | change))
    code, err = run_cli(capsys, "import-mgg", str(f), "--out", str(tmp_path / "ds"))
    assert code == 2 and err.startswith(f"error: MGG file {f}: {start}") and "\n" not in err
    assert files_under(tmp_path) == {"bad.json"}


def test_import_names_the_file_whose_joints_do_not_fit_the_gripper(tmp_path, capsys):
    f = tmp_path / "wide.json"
    f.write_text(json.dumps(mgg_doc(j=5, gripper="franka_panda")))
    code, err = run_cli(capsys, "import-mgg", str(f), "--out", str(tmp_path / "ds"))
    assert code == 2 and "\n" not in err
    assert err.startswith(
        f"error: MGG file {f}: 'dofs' has shape (6, 5), but gripper franka_panda has 2 joints"
    )
    f.write_text(json.dumps(mgg_doc(j=2, gripper="shadow")))
    code, err = run_cli(capsys, "import-mgg", str(f), "--out", str(tmp_path / "ds"))
    assert code == 2 and err.startswith(f"error: MGG file {f}: unknown gripper 'shadow'")
    assert files_under(tmp_path) == {"wide.json"}


def test_import_needs_files_and_refuses_two_for_one_shard(tmp_path, capsys):
    code, err = run_cli(capsys, "import-mgg", "--out", str(tmp_path / "e4"))
    assert code == 2 and err.startswith("error: no MGG files given") and "FILE.json" in err
    assert not (tmp_path / "e4").exists()
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    for f in (a, b):
        f.write_text(json.dumps(mgg_doc(j=2, gripper="franka_panda")))
    with pytest.raises(SeededGraspError, match="both hold franka_panda/025_mug") as e:
        import_mgg([a, b], tmp_path / "ds")
    assert str(a) in str(e.value) and str(b) in str(e.value)


def test_export_refuses_a_missing_or_empty_dataset(tmp_path, capsys):
    out = tmp_path / "e1"
    code, err = run_cli(capsys, "export-mgg", str(tmp_path / "nonexistent"), "--out", str(out))
    assert (code, err) == (2, f"error: dataset folder {tmp_path / 'nonexistent'} does not exist")
    (tmp_path / "file").write_text("x")
    code, err = run_cli(capsys, "export-mgg", str(tmp_path / "file"), "--out", str(out))
    assert code == 2 and err.endswith("is a file, not a folder")
    (tmp_path / "empty" / "midair" / "allegro").mkdir(parents=True)
    code, err = run_cli(capsys, "export-mgg", str(tmp_path / "empty"), "--out", str(out))
    assert code == 2 and err.startswith(
        f"error: {tmp_path / 'empty'} holds no mid-air grasp shards"
    )
    assert not out.exists()


def test_export_refuses_a_shard_key_that_is_not_plain_names(tmp_path, capsys):
    rng = np.random.default_rng(1)
    arrays = {
        "pose": np.concatenate([rng.normal(size=(3, 3)), np.tile([1.0, 0, 0, 0], (3, 1))], 1),
        "joints": rng.uniform(0, 0.04, (3, 2)),
        "axis_pass": np.ones((3, 6), bool),
        "passed": np.ones(3, bool),
    }
    root = tmp_path / "ds"
    write_shard(
        root, schema.midair_path("franka_panda", "x"), "midair", "franka_panda/../../evil", arrays
    )
    out = tmp_path / "j" / "k"
    code, err = run_cli(capsys, "export-mgg", str(root), "--out", str(out))
    assert code == 2 and "object_id '../../evil' is not a plain name" in err, err
    assert not (tmp_path / "j").exists() and not list(tmp_path.glob("*evil*"))
