"""``seededgrasp eval-offsets``: an eval folder's grasps tested again, moved and turned.

Known truths: the moves are exact rigid motions (analytic); a move of nothing gives the
recorded outcome back (deterministic physics); a palm 30 cm back lifts nothing, and loses
every lift the grasps as they were made (paired counts). Resume, refusals and the one-line
errors."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from seededgrasp.cli import main
from seededgrasp.evaluation import runner
from seededgrasp.evaluation.config import EvalConfig
from seededgrasp.evaluation.offsets import AS_IS, OffsetsConfig, markdown, moved_poses, offsets


@pytest.fixture(scope="module")
def gt_folder(mini_data, tmp_path_factory):
    """The ground-truth row of the mini dataset (one grasp per trial, some lift)."""
    out = tmp_path_factory.mktemp("offsets") / "gt"
    runner.evaluate(
        EvalConfig(data=mini_data, out=out, gripper="franka_panda", trials_per_scene=3),
        progress=False,
    )
    return out


def test_the_moves_are_exact_rigid_motions_about_the_approach_axis(tmp_path):
    cfg = OffsetsConfig(tmp_path, tmp_path / "o", back=(0.01, -0.005), yaw=(90.0,))
    rot = Rotation.from_euler("xyz", [0.3, -0.2, 1.1]).as_matrix()
    palm, axis = np.array([0.1, -0.2, 0.3]), np.array([0.0, 0.0, 1.0])
    a = rot @ axis
    (p1, r1), (p2, r2), (p3, r3) = moved_poses(palm, rot, axis, cfg)
    np.testing.assert_allclose(p1, palm - 0.01 * a)  # 1 cm away from the object
    np.testing.assert_allclose(p2, palm + 0.005 * a)  # 5 mm in
    assert r1 is rot and r2 is rot
    np.testing.assert_allclose(p3, palm)  # a turn keeps the palm point ...
    np.testing.assert_allclose(r3 @ axis, a, atol=1e-12)  # ... and the approach axis
    x, x3 = rot[:, 0], r3[:, 0]
    np.testing.assert_allclose(x3, np.cross(a, x), atol=1e-12)  # 90 deg right-handed about a
    assert cfg.moves == ["back 10 mm", "back -5 mm", "yaw 90 deg"]


def test_no_move_gives_the_recorded_outcomes_and_a_far_one_nothing(gt_folder, tmp_path):
    cfg = OffsetsConfig(gt_folder, tmp_path / "o", back=(0.0, 0.3), yaw=(0.0,))
    s = offsets(cfg, progress=False)
    rows = s["per_gripper"]["franka_panda"]
    assert s["moves"] == [AS_IS, "back 0 mm", "back 300 mm", "yaw 0 deg"]
    report = json.loads((gt_folder / "report.json").read_text())["per_gripper"]["franka_panda"]
    assert rows[AS_IS]["trials"] == report["trials"] >= 3
    assert rows[AS_IS]["successes"] == report["successes"] > 0
    for still in ("back 0 mm", "yaw 0 deg"):  # deterministic physics: the same outcomes
        assert {k: rows[still][k] for k in rows[AS_IS]} == rows[AS_IS]
        assert (rows[still]["gained"], rows[still]["lost"], rows[still]["p_mcnemar"]) == (0, 0, 1)
    far = rows["back 300 mm"]
    assert far["successes"] == 0 and far["failures"] == {"no_contact": far["trials"]}
    ok = rows[AS_IS]["successes"]  # paired: every lift is lost, none gained
    assert (far["gained"], far["lost"]) == (0, ok)
    assert far["p_mcnemar"] == pytest.approx(min(1.0, 2 * 0.5**ok))
    assert "gained" not in rows[AS_IS]
    assert s["source"]["policy"] == "ground-truth" and s["source"]["checkpoint"] is None
    lo, hi = rows[AS_IS]["ci95"]
    assert lo <= rows[AS_IS]["rate"] <= hi
    table = markdown(s)
    assert "| franka_panda |" in table and "back 300 mm" in table and "**" in table
    assert json.loads((tmp_path / "o" / "offsets.json").read_text()) == s


def test_a_rerun_resumes_and_other_moves_are_refused(gt_folder, tmp_path, capsys):
    out = tmp_path / "o"
    first = offsets(OffsetsConfig(gt_folder, out, back=(0.002,), yaw=()), progress=False)
    files = sorted((out / "records").glob("*/*/*.json"))
    stamps = [f.stat().st_mtime_ns for f in files]
    again = offsets(OffsetsConfig(gt_folder, out, back=(0.002,), yaw=()), progress=False)
    assert again == first and [f.stat().st_mtime_ns for f in files] == stamps
    capsys.readouterr()
    with pytest.raises(SystemExit) as e:
        main(["eval-offsets", "--records", str(gt_folder), "--out", str(out), "--back", "0.004"])
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and "other settings (back, yaw differ;" in err
    assert len(err.splitlines()) == 1


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["--back", "nan"], "must be finite numbers"),
        (["--back", "--yaw"], "give at least one --back (m) or --yaw (degrees)"),
        (["--gripper", "allegro"], "has no records of allegro; it has franka_panda"),
    ],
)
def test_bad_input_is_one_line(gt_folder, tmp_path, capsys, args, says):
    with pytest.raises(SystemExit) as e:
        main(["eval-offsets", "--records", str(gt_folder), "--out", str(tmp_path / "o"), *args])
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and says in err and len(err.splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_a_folder_that_is_not_an_eval_is_refused(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["eval-offsets", "--records", str(tmp_path / "none"), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and "not an eval folder" in err and len(err.splitlines()) == 1
