"""``seededgrasp eval-offsets``: an eval folder's grasps tested again, moved and turned.

Known truths: the moves are exact rigid motions (analytic); a move of nothing gives the
recorded outcome back (deterministic physics); a palm 30 cm back lifts nothing, and loses
every lift the grasps as they were made (paired counts). Resume, refusals and the one-line
errors."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from seededgrasp.cli import main
from seededgrasp.evaluation import runner
from seededgrasp.evaluation.config import EvalConfig
from seededgrasp.evaluation.offsets import (
    AS_IS,
    OffsetsConfig,
    markdown,
    moved_grasps,
    offsets,
    side_axes,
)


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
    joints = np.array([0.01, 0.02])
    hand = SimpleNamespace(approach_axis=axis, open_joints=joints, closed_joints=joints)
    (p1, r1, q1), (p2, r2, q2), (p3, r3, q3) = moved_grasps(palm, rot, joints, hand, cfg)
    assert q1 is joints and q2 is joints and q3 is joints  # pose moves keep the fingers
    np.testing.assert_allclose(p1, palm - 0.01 * a)  # 1 cm away from the object
    np.testing.assert_allclose(p2, palm + 0.005 * a)  # 5 mm in
    assert r1 is rot and r2 is rot
    np.testing.assert_allclose(p3, palm)  # a turn keeps the palm point ...
    np.testing.assert_allclose(r3 @ axis, a, atol=1e-12)  # ... and the approach axis
    x, x3 = rot[:, 0], r3[:, 0]
    np.testing.assert_allclose(x3, np.cross(a, x), atol=1e-12)  # 90 deg right-handed about a
    assert cfg.moves == ["back 10 mm", "back -5 mm", "yaw 90 deg"]


def test_a_finger_move_opens_part_way_and_keeps_the_palm(tmp_path):
    cfg = OffsetsConfig(tmp_path, tmp_path / "o", back=(), yaw=(), open=(0.0, 0.25, 1.0, -0.5))
    rot, palm = np.eye(3), np.array([0.1, -0.2, 0.3])
    joints, open_joints = np.array([0.8, -0.4, 0.0]), np.array([0.0, 0.4, 0.0])
    closed = np.array([1.6, -0.4, 0.5])
    hand = SimpleNamespace(approach_axis=np.array([0.0, 0.0, 1.0]), open_joints=open_joints)
    hand.closed_joints = closed
    moved = moved_grasps(palm, rot, joints, hand, cfg)
    for p, r, _ in moved:
        assert p is palm and r is rot
    np.testing.assert_allclose(moved[0][2], joints)  # nothing
    np.testing.assert_allclose(moved[1][2], [0.6, -0.2, 0.0])  # a quarter of the way
    np.testing.assert_allclose(moved[2][2], open_joints)  # fully open
    np.testing.assert_allclose(moved[3][2], [1.2, -0.4, 0.25])  # half way to closed
    assert cfg.moves == ["open 0", "open 0.25", "open 1", "open -0.5"]


def test_a_side_move_goes_across_the_approach_along_the_hand_axes(tmp_path):
    cfg = OffsetsConfig(tmp_path, tmp_path / "o", back=(), yaw=(), side=(0.005, -0.01))
    rot = Rotation.from_euler("xyz", [0.4, 0.1, -0.7]).as_matrix()
    palm, joints = np.array([0.1, -0.2, 0.3]), np.zeros(2)
    hand = SimpleNamespace(approach_axis=np.array([0.0, 1.0, 0.0]))  # the Robotiq's: along y
    moved = moved_grasps(palm, rot, joints, hand, cfg)
    assert side_axes(hand.approach_axis) == "xz" and side_axes(np.array([0, 0, -1.0])) == "xy"
    assert cfg.moves == ["side u 5 mm", "side v 5 mm", "side u -10 mm", "side v -10 mm"]
    steps = [(0.005, 0), (0.005, 2), (-0.01, 0), (-0.01, 2)]
    for (p, r, q), (d, i) in zip(moved, steps, strict=True):
        np.testing.assert_allclose(p, palm + d * rot[:, i])  # along hand x, then hand z
        assert r is rot and q is joints
        assert abs(np.dot(p - palm, rot[:, 1])) < 1e-12  # nothing along the approach


def test_no_move_gives_the_recorded_outcomes_and_a_far_one_nothing(gt_folder, tmp_path):
    cfg = OffsetsConfig(
        gt_folder, tmp_path / "o", back=(0.0, 0.3), yaw=(0.0,), side=(0.0,), open=(0.0,)
    )
    s = offsets(cfg, progress=False)
    rows = s["per_gripper"]["franka_panda"]
    assert s["moves"] == [AS_IS, "back 0 mm", "back 300 mm", "yaw 0 deg"] + [
        "side u 0 mm",
        "side v 0 mm",
        "open 0",
    ]
    assert s["side_axes"] == {"franka_panda": "xy"}  # the Panda approaches along its z
    report = json.loads((gt_folder / "report.json").read_text())["per_gripper"]["franka_panda"]
    assert rows[AS_IS]["trials"] == report["trials"] >= 3
    assert rows[AS_IS]["successes"] == report["successes"] > 0
    for still in (
        "back 0 mm",
        "yaw 0 deg",
        "side u 0 mm",
        "side v 0 mm",
        "open 0",
    ):  # deterministic physics: the same outcomes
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
    assert table.endswith("Side axes (u, v): franka_panda x, y.")
    assert json.loads((tmp_path / "o" / "offsets.json").read_text()) == s


def test_a_rerun_resumes_and_other_moves_are_refused(gt_folder, tmp_path, capsys):
    out = tmp_path / "o"
    first = offsets(OffsetsConfig(gt_folder, out, back=(0.002,), yaw=()), progress=False)
    files = sorted((out / "records").glob("*/*/*.json"))
    stamps = [f.stat().st_mtime_ns for f in files]
    again = offsets(OffsetsConfig(gt_folder, out, back=(0.002,), yaw=()), progress=False)
    assert again == first and [f.stat().st_mtime_ns for f in files] == stamps
    saved = json.loads((out / "config.json").read_text())  # a folder from before --open
    del saved["config"]["open"], saved["config"]["side"]
    (out / "config.json").write_text(json.dumps(saved))
    older = offsets(OffsetsConfig(gt_folder, out, back=(0.002,), yaw=()), progress=False)
    assert older == first and [f.stat().st_mtime_ns for f in files] == stamps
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
        (["--back", "--yaw"], "give at least one --back (m), --yaw (degrees), --side (m) or"),
        (["--side", "inf"], "--back, --yaw and --side must be finite numbers"),
        (["--open", "1.5"], "--open takes fractions in [-1, 1] (> 0 toward the open joints"),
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
