"""Numpy forward kinematics against MuJoCo's own ``mj_kinematics`` and an analytic case."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import seededgrasp.grippers as grippers
from seededgrasp.errors import SeededGraspError


def test_fk_matches_mj_kinematics(gripper):
    rng = np.random.default_rng(7)
    lo, hi = gripper.joint_limits.T
    q = rng.uniform(lo - 0.2, hi + 0.2, size=(12, gripper.num_joints))  # limits don't matter
    poses = gripper.fk(q)
    data = mujoco.MjData(gripper.model)
    for i in range(len(q)):
        data.qpos[:] = q[i]
        mujoco.mj_kinematics(gripper.model, data)
        for name, T in poses.items():
            b = gripper.model.body(name).id
            np.testing.assert_allclose(T[i, :3, 3], data.xpos[b], atol=1e-9)
            np.testing.assert_allclose(T[i, :3, :3], data.xmat[b].reshape(3, 3), atol=1e-9)
            np.testing.assert_array_equal(T[i, 3], [0, 0, 0, 1])


def test_fk_single_equals_batched(gripper):
    q = gripper.closed_joints
    single, batched = gripper.fk(q), gripper.fk(q[None])
    assert set(single) == set(batched) == set(gripper.body_names)
    for name in single:
        assert single[name].shape == (4, 4) and batched[name].shape == (1, 4, 4)
        np.testing.assert_allclose(single[name], batched[name][0], atol=0)
    np.testing.assert_allclose(single[gripper.root_body], np.eye(4))


def test_panda_finger_pose_is_analytic():
    g = grippers.load("franka_panda")
    poses = g.fk(np.array([0.03, 0.01]))
    # URDF: joints at z = 0.0584, left axis +y, right axis -y
    np.testing.assert_allclose(poses["panda_leftfinger"][:3, 3], [0, 0.03, 0.0584], atol=1e-12)
    np.testing.assert_allclose(poses["panda_rightfinger"][:3, 3], [0, -0.01, 0.0584], atol=1e-12)


def test_fk_rejects_wrong_shape():
    g = grippers.load("franka_panda")
    with pytest.raises(SeededGraspError, match=r"shape \(2,\)"):
        g.fk(np.zeros(3))
