"""The robot-facing grasp form: 4x4 poses that agree with the palm point and quaternion, the
pre-grasp, frame changes that round-trip, and the .npz that holds the same numbers."""

from __future__ import annotations

import numpy as np
import pytest

from seededgrasp.geometry import quat_to_matrix
from seededgrasp.predict.output import (
    grasp_json,
    root_pose,
    transform_grasps,
    write_grasps_npz,
)


@pytest.fixture(scope="module")
def batch(model, scene):
    seed = int(np.flatnonzero(scene.labels == 0)[0])
    return model.grasps_at(scene, seed, "allegro", k=6, seed=1)


def test_root_pose_puts_the_palm_point_at_the_palm():
    rng = np.random.default_rng(0)
    from scipy.spatial.transform import Rotation

    rot = Rotation.random(5, random_state=1).as_matrix()
    palm, pp = rng.normal(size=(5, 3)), np.array([0.01, -0.02, 0.1])
    T = root_pose(palm, rot, pp)
    assert T.shape == (5, 4, 4)
    np.testing.assert_allclose(T[:, 3], np.tile([0, 0, 0, 1.0], (5, 1)))
    np.testing.assert_allclose(np.einsum("kij,j->ki", T, np.append(pp, 1.0))[:, :3], palm)


def test_every_pose_of_a_grasp_agrees(model, batch):
    hand = model.gripper("allegro")
    for r in range(len(batch)):
        g = grasp_json(hand, batch, r, pregrasp_m=0.08)
        T_root, T_palm, T_pre = (np.asarray(g[k]) for k in ("T_root", "T_palm", "T_pregrasp"))
        R = quat_to_matrix(np.asarray(g["quaternion"]))
        for T in (T_root, T_palm, T_pre):
            np.testing.assert_allclose(T[:3, :3], R, atol=1e-9)
        np.testing.assert_allclose(T_palm[:3, 3], g["position"], atol=1e-12)
        np.testing.assert_allclose(T_root @ np.append(hand.palm_point, 1), T_palm[:, 3], atol=1e-9)
        a = np.asarray(g["approach"])
        assert abs(np.linalg.norm(a) - 1) < 1e-9
        np.testing.assert_allclose(a, R @ hand.approach_axis, atol=1e-9)
        np.testing.assert_allclose(T_root[:3, 3] - T_pre[:3, 3], 0.08 * a, atol=1e-12)
        assert list(g["pregrasp_joints"]) == list(hand.joint_names)
        np.testing.assert_allclose(list(g["pregrasp_joints"].values()), hand.open_joints)
        assert list(g["joints"]) == list(hand.joint_names)


def test_a_frame_change_round_trips_and_moves_every_pose(model, batch):
    from scipy.spatial.transform import Rotation

    hand = model.gripper("allegro")
    grasps = [grasp_json(hand, batch, r) for r in range(len(batch))]
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", [0.3, -1.1, 2.0]).as_matrix()
    T[:3, 3] = [0.5, -0.2, 1.3]
    moved = transform_grasps(grasps, T)
    back = transform_grasps(moved, np.linalg.inv(T))
    for a, m, b in zip(grasps, moved, back, strict=True):
        np.testing.assert_allclose(np.asarray(m["T_root"]), T @ np.asarray(a["T_root"]), atol=1e-9)
        np.testing.assert_allclose(np.asarray(m["T_palm"])[:3, 3], m["position"], atol=1e-9)
        np.testing.assert_allclose(
            quat_to_matrix(np.asarray(m["quaternion"])), np.asarray(m["T_root"])[:3, :3], atol=1e-9
        )
        for key in ("position", "approach", "T_root", "T_palm", "T_pregrasp"):
            np.testing.assert_allclose(np.asarray(b[key]), np.asarray(a[key]), atol=1e-9)
        assert m["joints"] == a["joints"] and m["score"] == a["score"]


def test_the_npz_holds_the_json_numbers(model, scene, tmp_path):
    seed = scene.points[np.flatnonzero(scene.labels == 1)[0]]
    pred = model.predict(
        scene, "", "franka_panda", k=5, seeder="point:" + ",".join(map(str, seed)), top=3
    )
    out = pred.to_json()
    path = write_grasps_npz(tmp_path / "g.npz", out)
    with np.load(path, allow_pickle=False) as z:
        assert z["T_root"].shape == (3, 4, 4) and z["T_pregrasp"].shape == (3, 4, 4)
        assert z["joints"].shape == (3, 2) and z["score"].shape == (3,)
        assert list(z["joint_names"]) == out["joint_names"]
        assert str(z["gripper"]) == "franka_panda" and str(z["frame"]) == "world"
        for i, g in enumerate(out["grasps"]):
            np.testing.assert_allclose(z["T_root"][i], g["T_root"])
            np.testing.assert_allclose(z["joints"][i], [g["joints"][n] for n in out["joint_names"]])
            assert z["collision_free"][i] == g["collision_free"]
    assert not list(tmp_path.glob("*.tmp*"))
