"""Adding a gripper without code: a folder with its URDF and a gripper.json."""

from __future__ import annotations

import json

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
