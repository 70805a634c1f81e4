"""The physics-release guard every resumable simulated output shares."""

import json
from pathlib import Path

import mujoco
import pytest

from seededgrasp import io
from seededgrasp.errors import SeededGraspError
from seededgrasp.sim import check_resume, check_same_physics
from shared_helpers import SmallConfig


def test_only_another_recorded_release_is_refused_in_one_line():
    check_same_physics(None, "old folder", "use a new --out")  # from before releases were kept
    check_same_physics(mujoco.__version__, "folder", "use a new --out")
    with pytest.raises(SeededGraspError) as err:
        check_same_physics("3.0.0", "runs/ev", "use a new --out")
    msg = str(err.value)
    assert msg.startswith("runs/ev was simulated with MuJoCo 3.0.0 and this is MuJoCo")
    assert "install mujoco==3.0.0 (constraints.txt) or use a new --out" in msg
    assert "\n" not in msg


def test_check_resume_compares_the_saved_config_field_by_field(tmp_path):
    check_resume(SmallConfig(), tmp_path, "runs")  # nothing saved yet: nothing to compare
    io.save_config(SmallConfig(name="run"), tmp_path)
    check_resume(SmallConfig(name="run"), tmp_path, "runs")  # the same settings resume
    check_resume(SmallConfig(name="run", out=Path("/else")), tmp_path, "runs", ignore=("out",))
    with pytest.raises(SeededGraspError) as e:
        check_resume(SmallConfig(name="other", sizes=(3,)), tmp_path, "runs", ignore=("out",))
    msg = str(e.value)
    assert f"{tmp_path} holds runs with other settings (name, sizes differ;" in msg
    assert "\n" not in msg and "use a new --out" in msg
    # only: just those fields count
    check_resume(SmallConfig(name="other"), tmp_path, "runs", only=("sizes",))
    with pytest.raises(SeededGraspError, match=r"\(sizes differ;"):
        check_resume(SmallConfig(name="other", sizes=(3,)), tmp_path, "runs", only=("sizes",))


def test_check_resume_upgrades_old_folders_and_refuses_bad_ones(tmp_path):
    path = io.save_config(SmallConfig(), tmp_path)
    data = json.loads(path.read_text())
    del data["config"]["nested"]  # a folder written before the field existed
    path.write_text(json.dumps(data))
    with pytest.raises(SeededGraspError, match=r"\(nested differ;"):
        check_resume(SmallConfig(), tmp_path, "runs")
    check_resume(
        SmallConfig(), tmp_path, "runs", upgrade=lambda old: old.setdefault("nested", {"k": 0.5})
    )
    # another MuJoCo release: refused, naming both releases
    path.write_text(json.dumps({**data, "versions": {"mujoco": "0.0.1"}}))
    with pytest.raises(SeededGraspError, match="MuJoCo 0.0.1 and this is MuJoCo"):
        check_resume(SmallConfig(), tmp_path, "runs")
    path.write_text('{"config": {"name": ')  # cut short
    with pytest.raises(SeededGraspError, match="not a config this project wrote"):
        check_resume(SmallConfig(), tmp_path, "runs")


def test_publish_config_checks_against_a_run_that_published_first(tmp_path):
    """Two runs started together on a new folder both pass check_resume (no config yet);
    the one that publishes second is checked against the first's settings, not written."""
    from functools import partial

    from seededgrasp.sim import publish_config

    out = tmp_path / "o"
    calls = []

    def racing():  # the other run publishes between this run's check and its link
        check_resume(SmallConfig(name="mine"), out, "runs")
        calls.append(1)
        if len(calls) == 1:
            io.save_config(SmallConfig(name="other"), out)

    with pytest.raises(SeededGraspError, match="name differ"):
        publish_config(SmallConfig(name="mine"), out, racing)
    saved = json.loads((out / "config.json").read_text())["config"]
    assert saved["name"] == "other" and [p.name for p in out.iterdir()] == ["config.json"]
    same = SmallConfig(name="other")
    publish_config(same, out, partial(check_resume, same, out, "runs"))  # the same joins it
    new = tmp_path / "n"
    publish_config(SmallConfig(name="new"), new, partial(check_resume, SmallConfig(), new, "r"))
    assert json.loads((new / "config.json").read_text())["config"]["name"] == "new"
