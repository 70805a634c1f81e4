"""Grasp poses and the placed gripper mesh against the gripper's own kinematics."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from seededgrasp import grippers
from seededgrasp.errors import SeededGraspError
from seededgrasp.geometry import matrix_to_quat
from seededgrasp.viz import as_pose, gripper_mesh
from seededgrasp.viz.grasps import decimate


def _random_grasp(hand, seed: int) -> dict:
    rng = np.random.default_rng(seed)
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    lo, hi = hand.joint_limits.T
    joints = lo + rng.uniform(size=hand.num_joints) * (hi - lo)
    return {
        "position": rng.uniform(-0.2, 0.2, 3).tolist(),
        "quaternion": q.tolist(),
        "joints": dict(zip(hand.joint_names, joints.tolist(), strict=True)),
    }


@pytest.mark.parametrize("name", ["franka_panda", "allegro"])
def test_mesh_holds_the_surface_points_at_the_pose(name):
    """Surface points (sampled on the same collision meshes, moved by fk and the grasp pose)
    lie on the placed mesh; the palm point lands on the grasp position."""
    hand = grippers.load(name)
    g = _random_grasp(hand, 1)
    pose = as_pose(g, hand)
    T = pose.hand_to_world(hand)
    np.testing.assert_allclose(T[:3, :3] @ hand.palm_point + T[:3, 3], g["position"], atol=1e-12)
    mesh = gripper_mesh(hand, g, max_faces=None)
    pts = hand.surface_points(pose.joints, 300, seed=0) @ T[:3, :3].T + T[:3, 3]
    dist, _ = cKDTree(np.vstack([mesh.vertices, mesh.sample(60000, seed=0)])).query(pts)
    assert np.percentile(dist, 95) < 0.004
    # a wrong pose (hand rotated 90 degrees) does not fit
    wrong = dict(
        g,
        quaternion=matrix_to_quat(
            pose.rotation @ np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])
        ).tolist(),
    )
    far, _ = cKDTree(gripper_mesh(hand, wrong, max_faces=None).vertices).query(pts)
    assert np.median(far) > 0.01


def test_dict_and_eval_grasp_agree():
    from seededgrasp.grasps.world import Grasp

    hand = grippers.load("allegro")
    g = _random_grasp(hand, 2)
    e = Grasp(
        np.array(g["position"]),
        np.array(g["quaternion"]),
        np.array([g["joints"][n] for n in hand.joint_names]),
    )
    a, b = as_pose(g, hand), as_pose(e, hand)
    np.testing.assert_allclose(a.rotation, b.rotation, atol=1e-12)
    np.testing.assert_allclose(a.joints, b.joints)
    with pytest.raises(SeededGraspError, match="16 joint"):
        as_pose(Grasp(e.palm_pos, e.quat, e.joints[:3]), hand)
    with pytest.raises(SeededGraspError, match="lack"):
        as_pose(dict(g, joints={}), hand)


def test_decimation_bounds_faces_and_keeps_the_shape():
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=5, radius=0.05)
    small = decimate(sphere, 800)
    assert len(small.faces) <= 800 < len(sphere.faces)
    np.testing.assert_allclose(np.linalg.norm(small.vertices, axis=1), 0.05, atol=2e-3)
    assert decimate(small, 10**6) is small
    hand = grippers.load("robotiq_3finger")
    g = _random_grasp(hand, 3)
    faces = len(gripper_mesh(hand, g, max_faces=3000).faces)  # from 22k; decimation is approximate
    assert 1500 < faces <= 1.25 * 3000
