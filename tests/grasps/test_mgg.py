"""MGG grasp files: round trip, MGG's own layout, joint order, import into the store."""

from __future__ import annotations

import json

import numpy as np
import pytest
import tyro

from seededgrasp.dataset import schema
from seededgrasp.dataset.mgg import import_mgg
from seededgrasp.dataset.store import read_shard, shard_info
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
        {"test_type": "axes_forces", "physics_dt": 0.002, "final_dofs": [[0.5] * 16] * 5},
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
    for k in ("final_dofs", "test_type", "controller", "runtime", "physics_dt", "timestamp"):
        assert g.extra[k] == doc[k]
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
