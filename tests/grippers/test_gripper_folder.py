"""Adding a gripper without code: a folder with its URDF and a gripper.json."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import seededgrasp.grippers as grippers
from seededgrasp.errors import SeededGraspError
from shared_helpers import PANDA_JSON, panda_folder


@pytest.fixture
def panda_copy(tmp_path):
    return panda_folder(tmp_path / "my_panda")


def test_folder_gripper_loads(panda_copy):
    g = grippers.load(panda_copy)
    assert g.name == "my_panda" and g.num_joints == 2
    np.testing.assert_allclose(g.open_joints, [0.03, 0.04])  # 0.05 clamped to the limit
    np.testing.assert_allclose(g.palm_point, [0, 0, 0.07])
    assert g.point_cloud(256).shape == (256, 3)
    assert grippers.load(str(panda_copy)) is g


def test_env_var_registers_folder(panda_copy, monkeypatch):
    monkeypatch.setenv("SEEDEDGRASP_GRIPPERS", str(panda_copy.parent))
    assert grippers.names()[-1] == "my_panda"
    assert grippers.load("my_panda").info.folder == panda_copy


def test_bad_gripper_json_names_the_field(panda_copy):
    bad = {k: v for k, v in PANDA_JSON.items() if k != "close_dir"}
    (panda_copy / "gripper.json").write_text(json.dumps(bad))
    with pytest.raises(SeededGraspError, match="missing fields close_dir"):
        grippers.load(panda_copy)
    bad = {**PANDA_JSON, "opened_dofs": [0.0, 0.0, 0.0]}
    (panda_copy / "gripper.json").write_text(json.dumps(bad))
    with pytest.raises(SeededGraspError, match="close_dir has 2 values but opened_dofs has 3"):
        grippers.load(panda_copy)


def test_folder_without_config_is_an_error(tmp_path):
    with pytest.raises(SeededGraspError, match="not a gripper folder"):
        grippers.load(tmp_path)


def _refused(folder, match: str, **fields) -> str:
    """Write PANDA_JSON with ``fields`` (None drops a key) and return the one-line error."""
    cfg = {k: v for k, v in {**PANDA_JSON, **fields}.items() if v is not None}
    (folder / "gripper.json").write_text(json.dumps(cfg))
    with pytest.raises(SeededGraspError, match=match) as err:
        grippers.load(folder)
    assert "\n" not in str(err.value)
    return str(err.value)


def test_contact_th_above_the_contact_links_is_refused(panda_copy):
    _refused(panda_copy, "contact_th is 5 but contact_names lists 3 distinct links", contact_th=5)
    # two names of one body (panda_grasptarget is fixed to panda_hand): 2 bodies for 3 contacts
    names = ["panda_hand", "panda_grasptarget", "panda_leftfinger"]
    msg = _refused(
        panda_copy,
        "contact_th is 3 but its contact_names are 2 bodies",
        contact_th=3,
        contact_names=names,
    )
    assert "lower contact_th to at most 2" in msg
    g = grippers.load(panda_folder(panda_copy.parent / "ok", contact_th=3))
    assert g.contact_threshold == 3 and len(g.contact_links) == 3


def test_non_finite_numbers_are_refused_in_every_field_used(panda_copy):
    for fields, match in (
        (
            {"opened_dofs": [float("nan"), 0.04]},
            r"opened_dofs must be a list of finite numbers, got \[nan, 0\.04\]",
        ),
        (
            {"palm_pose": [0, 0, float("inf"), 1, 0, 0, 0]},
            r"palm_pose must be a list of finite numbers, got \[0, 0, inf",
        ),
        ({"density": float("-inf")}, r"density must be a finite number > 0 \(kg/m\^3\), got -inf"),
        (
            {"actuator": {"slide": {"kp": float("nan")}}},
            r"actuator\.slide: actuator setting kp=nan must be a finite number",
        ),
        ({"contact_th": float("nan")}, "contact_th must be a whole number, got nan"),
    ):
        _refused(panda_copy, match, **fields)
    text = json.dumps({**PANDA_JSON, "opened_dofs": [float("nan"), 0.04]})
    assert "NaN" in text  # what Python's json writes and reads back


def test_numbers_must_be_numbers(panda_copy):
    _refused(panda_copy, "opened_dofs must be a list of finite numbers", opened_dofs=["0.04", 0.04])
    _refused(panda_copy, "contact_th must be a whole number, got 2.5", contact_th=2.5)
    _refused(panda_copy, "EF_axis must be a whole number, got True", EF_axis=True)
    _refused(panda_copy, "mesh_scale must be null or a finite number > 0", mesh_scale="mm")
    _refused(panda_copy, "contact_names must be a list of link names", contact_names="panda_hand")


def test_unknown_keys_and_values_are_refused_with_the_valid_ones(panda_copy):
    msg = _refused(
        panda_copy, "unknown field 'closedir' \\(did you mean 'close_dir'\\?\\)", closedir=[-1, -1]
    )
    assert "valid: EF_axis, contact_names" in msg and "actuator" in msg
    msg = _refused(
        panda_copy,
        "unknown joint type 'hing' \\(did you mean 'hinge'\\?\\)",
        actuator={"hing": {"kp": 1}},
    )
    assert msg.endswith("valid: hinge, slide")
    _refused(
        panda_copy,
        "unknown setting 'kpp'.*valid: kp, force, armature, damping",
        actuator={"slide": {"kpp": 1}},
    )
    _refused(panda_copy, "colliders must be one of collision, visual, got 'mesh'", colliders="mesh")
    _refused(panda_copy, "joint_order must be one of isaac, urdf, got 'xyz'", joint_order="xyz")
    # MGG's own extra fields may be copied over: accepted, unused
    (panda_copy / "gripper.json").write_text(json.dumps({**PANDA_JSON, "physics_frequency": 60}))
    assert grippers.info(panda_copy).name == "my_panda"


def test_bad_names_are_refused(panda_copy, tmp_path):
    for name in ("a/b", "", "../x", 3):
        _refused(
            panda_copy, "is not a gripper name .it names folders.; use only letters", name=name
        )
    msg = _refused(
        panda_copy, "is named 'franka_panda', like the built-in gripper", name="franka_panda"
    )
    assert "my_franka_panda" in msg
    # named after a built-in by its folder
    with pytest.raises(SeededGraspError, match="like the built-in gripper"):
        grippers.load(panda_folder(tmp_path / "x" / "allegro"))


def test_list_shows_the_good_folders_and_names_the_bad(tmp_path, monkeypatch):
    base = tmp_path / "grippers"
    panda_folder(base / "good_one")
    panda_folder(base / "slash", name="a/b")
    panda_folder(base / "shadow", name="franka_panda")
    monkeypatch.setenv("SEEDEDGRASP_GRIPPERS", str(base))
    r = subprocess.run(
        [sys.executable, "-c", "from seededgrasp.cli import main; main()", "grippers", "list"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    rows = [line.split()[:2] for line in r.stdout.splitlines()]
    assert ["good_one", "2"] in rows and ["franka_panda", "2"] in rows and len(rows) == 5
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 3 and "2 gripper folder(s) could not be read" in lines[-1]
    assert any(str(base / "slash") in ln and "'a/b' is not a gripper name" in ln for ln in lines)
    assert any(str(base / "shadow") in ln and "'franka_panda'" in ln for ln in lines)
    assert all("off $SEEDEDGRASP_GRIPPERS" in ln for ln in lines[:2])
    # loading by name names the bad folder and the fix
    with pytest.raises(SeededGraspError, match="(shadow|slash) off \\$SEEDEDGRASP_GRIPPERS"):
        grippers.load("good_one")
    # the good folder still loads by its path
    assert grippers.load(base / "good_one").name == "good_one"


def test_two_folders_with_one_name_are_refused(tmp_path, monkeypatch):
    a = panda_folder(tmp_path / "a" / "hand_a", name="twin")
    b = panda_folder(tmp_path / "b" / "hand_b", name="twin")
    monkeypatch.setenv("SEEDEDGRASP_GRIPPERS", os.pathsep.join([str(a), str(b)]))
    with pytest.raises(SeededGraspError, match="both named 'twin'") as err:
        grippers.names()
    assert str(a) in str(err.value) and str(b) in str(err.value)
    # the same folder reached twice is one gripper
    monkeypatch.setenv("SEEDEDGRASP_GRIPPERS", os.pathsep.join([str(a), str(a.parent)]))
    assert grippers.names().count("twin") == 1
